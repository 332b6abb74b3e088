"""The keys of each end: the node (from its ``security.*`` parameters) and the tools (from
their options, else the environment).

A tool (the yard stream, the demo display, the recorder, the live replay, the test client)
signs with the key file named by its option or by ``$HUMP_PREDICTOR_SIGNING_KEY`` and
verifies envelopes with the trusted-keys file named by its option or by
``$HUMP_PREDICTOR_TRUSTED_KEYS``; an empty value means none.
"""

from __future__ import annotations

import os

from hump_predictor.checks import InputError
from hump_predictor.interface import MEASUREMENT_TYPE, RELEASE_TYPE
from hump_predictor.params.config import SecurityConfig
from hump_predictor.security.checks import Policy, Signer, Verifier
from hump_predictor.security.keys import NO_KEYS, load_signing_key, load_trusted_keys

SIGNING_KEY_ENV = "HUMP_PREDICTOR_SIGNING_KEY"
TRUSTED_KEYS_ENV = "HUMP_PREDICTOR_TRUSTED_KEYS"
AGED_TYPES = (RELEASE_TYPE, MEASUREMENT_TYPE)
"""The input types whose age is checked: events used as current.  Track occupancy is a state,
valid until the next report however old; an old wind sample is flagged WIND_STALE by the wind
estimate (wind.stale_after_s), never used as current wind."""


def node_policy(config: SecurityConfig) -> Policy:
    """The node's checks of its inputs."""
    return Policy(
        require_authentication=config.require_authentication,
        max_age_s=config.max_age_s,
        future_tolerance_s=config.future_tolerance_s,
        aged_types=AGED_TYPES,
    )


def node_keys(config: SecurityConfig) -> tuple[Verifier, Signer | None]:
    """The node's verifier of its inputs and the signer of its envelopes.

    Raises InputError naming the parameter (an empty key file while authentication is
    required) or the file (unreadable, malformed, or open to others: mode named).
    """
    if config.require_authentication:
        for name, path in (
            ("security.trusted_keys_file", config.trusted_keys_file),
            ("security.signing_key_file", config.signing_key_file),
        ):
            if not path:
                raise InputError(
                    name,
                    path,
                    "-",
                    "a key file (hump-predictor keys new), or security.require_authentication: "
                    "false, the explicit mode that accepts unauthenticated messages",
                )
    trusted = load_trusted_keys(config.trusted_keys_file) if config.trusted_keys_file else NO_KEYS
    signer = Signer(load_signing_key(config.signing_key_file)) if config.signing_key_file else None
    return Verifier(trusted, node_policy(config)), signer


def _named(option: str | None, variable: str) -> str:
    return os.environ.get(variable, "") if option is None else option


def tool_signer(signing_key: str | None = None) -> Signer | None:
    """The signer of a tool: the key file ``signing_key``, else ``$HUMP_PREDICTOR_SIGNING_KEY``;
    None when both are empty (the tool sends unauthenticated messages)."""
    path = _named(signing_key, SIGNING_KEY_ENV)
    return Signer(load_signing_key(path)) if path else None


def tool_verifier(trusted_keys: str | None = None) -> Verifier | None:
    """The verifier of what a tool reads (envelopes): the trusted-keys file ``trusted_keys``,
    else ``$HUMP_PREDICTOR_TRUSTED_KEYS``; None when both are empty (nothing is verified, and
    the tool says so).  No time window: a display may show, and a recorder keep, an envelope
    of any age; signature, source, key and sequence are checked."""
    path = _named(trusted_keys, TRUSTED_KEYS_ENV)
    return Verifier(load_trusted_keys(path), Policy()) if path else None

"""Hypothesis settings profiles, registered and loaded by test/conftest.py.

- ``ci`` (the default: ``make test``, ``make test-fast``, plain pytest, CI): derandomized, so
  every run draws the same examples and a result never depends on the run; no example
  database, no deadline and no too-slow health check (both depend on the machine's load);
  a failure prints the blob that reproduces it.
- ``explore`` (``make fuzz``, or ``pytest --hypothesis-profile=explore``): new random examples
  on every run, ``EXPLORE_FACTOR`` times as many for the tests that take their budget from
  :func:`examples`, and the example database in ``.hypothesis/`` replays what failed before.

A test's own ``@settings(...)`` inherits every field it does not set from the loaded profile,
so none of them sets ``derandomize`` or a seed.
"""

from __future__ import annotations

from hypothesis import HealthCheck, settings

CI = "ci"
EXPLORE = "explore"
# The explore profile's budget, as a multiple of a test's make-test budget.
EXPLORE_FACTOR = 20
_DEFAULT_EXAMPLES = 100  # hypothesis' own max_examples


def register() -> None:
    """Register both profiles and load ``ci`` (``--hypothesis-profile`` loads another later)."""
    timing_free = {"deadline": None, "suppress_health_check": [HealthCheck.too_slow]}
    settings.register_profile(CI, derandomize=True, database=None, print_blob=True, **timing_free)
    settings.register_profile(
        EXPLORE,
        derandomize=False,
        max_examples=_DEFAULT_EXAMPLES * EXPLORE_FACTOR,
        print_blob=True,
        **timing_free,
    )
    settings.load_profile(CI)


def examples(budget: int) -> int:
    """``max_examples`` for a property test that runs ``budget`` examples in ``make test``.

    Scaled by the loaded profile's ``max_examples`` over hypothesis' default (1 for ``ci``,
    ``EXPLORE_FACTOR`` for ``explore`` and for the profiles pytest derives from it, such as
    ``--hypothesis-verbosity``). Read when the test module is imported, after the profile is
    loaded.
    """
    return budget * max(1, settings.default.max_examples // _DEFAULT_EXAMPLES)

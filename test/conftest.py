"""Session-wide test settings.

- DDS traffic stays on this machine and on a domain of our own (exported to os.environ, so
  every subprocess a test starts inherits it).
- Keys (test/helpers/keys.py): made once per session, exported to os.environ like the domain.
- Hypothesis profiles (test/helpers/profiles.py): ``ci`` by default, derandomized.
- Tiers: every test gets the marker of its folder (test/unit, test/property, test/dds,
  test/replay), and only that one, so markers and folders map one-to-one.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from helpers import keys, profiles
from hump_predictor.security.endpoints import SIGNING_KEY_ENV, TRUSTED_KEYS_ENV

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
if not os.environ.get("ROS_DOMAIN_ID"):
    # 1..101, from the pid, so parallel sessions are unlikely to share a domain.
    os.environ["ROS_DOMAIN_ID"] = str(os.getpid() % 101 + 1)

profiles.register()

# Every YardClient and tool of the session signs as the test yard source and verifies the
# node's envelopes; every node under test gets its key files from helpers/params.py.  A test
# of the unauthenticated mode says so explicitly (signing_key="" and
# security.require_authentication false).
_KEYRING = keys.session_keyring()
os.environ[SIGNING_KEY_ENV] = str(_KEYRING.yard_key)
os.environ[TRUSTED_KEYS_ENV] = str(_KEYRING.trusted)

TEST_DIR = Path(__file__).resolve().parent
TIERS = ("unit", "property", "dds", "replay", "browser")


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption(
        "--fuzz-messages",
        type=int,
        default=2000,
        help="fuzzed messages per input topic in test/dds/test_fuzz.py (issue 7: "
        ">= 2,000 by default; `make fuzz` sends 20,000)",
    )


def tier_of(path: Path) -> str:
    """The tier of a test file: the folder under test/ it lies in."""
    parts = path.resolve().relative_to(TEST_DIR).parts
    if len(parts) < 2 or parts[0] not in TIERS:
        raise pytest.UsageError(f"{path}: a test lives in one of test/{{{','.join(TIERS)}}}/")
    return parts[0]


# First, so that `-m <tier>` (applied by pytest's own hook) sees the markers.
@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        if not item.path.resolve().is_relative_to(TEST_DIR):
            continue  # collected from outside test/ on the command line: not ours to sort
        tier = tier_of(item.path)
        other = {m.name for m in item.iter_markers() if m.name in TIERS} - {tier}
        if other:
            raise pytest.UsageError(
                f"{item.nodeid}: marked {sorted(other)} but lies in test/{tier}/ "
                "(the folder gives the tier)"
            )
        item.add_marker(getattr(pytest.mark, tier))


@pytest.fixture(scope="module")
def ros():
    """rclpy initialised for one test module (imported here, not at the top: the core tests
    check that nothing they import loads rclpy)."""
    import rclpy

    rclpy.init()
    yield
    rclpy.try_shutdown()

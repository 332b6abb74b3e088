"""Session-wide test settings: keep DDS traffic on this machine and on a domain of our own.

Exported to os.environ so that every subprocess a test starts inherits it.
"""

import os

import pytest

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
if not os.environ.get("ROS_DOMAIN_ID"):
    # 1..101, from the pid, so parallel sessions are unlikely to share a domain.
    os.environ["ROS_DOMAIN_ID"] = str(os.getpid() % 101 + 1)


def pytest_addoption(parser) -> None:
    parser.addoption(
        "--fuzz-messages",
        type=int,
        default=2000,
        help="fuzzed messages per input topic in test_fuzz_dds.py (issue 7: "
        ">= 2,000 by default; `make fuzz` sends 20,000)",
    )


@pytest.fixture(scope="module")
def ros():
    """rclpy initialised for one test module (imported here, not at the top: the core tests
    check that nothing they import loads rclpy)."""
    import rclpy

    rclpy.init()
    yield
    rclpy.try_shutdown()

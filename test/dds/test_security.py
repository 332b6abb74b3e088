"""Who can reach hump_predictor_node, measured over real Fast DDS (see docs/security.md).

- The Fast DDS of the pinned wheels is built without DDS-Security: a node given a complete,
  valid SROS2 keystore refuses to start, so DDS-level authentication and access control are
  not available here; the messages carry their own (issue 16, test_security_auth.py).
- A stranger on the node's domain with no yard keys gets no envelope for its releases and
  cannot take a genuine release's sequence number; it can still call the parameter services
  (the calibration lock refuses calibration changes from everyone) and the lifecycle services
  (unless ``lifecycle.external_control: false``).
- A participant on another domain cannot reach the node.
- Another host (network namespaces; needs root, skipped otherwise), under every
  ``ROS_AUTOMATIC_DISCOVERY_RANGE``: ``LOCALHOST`` alone lets a stranger that names this host as
  a static peer in; the loopback-only profile (config/loopback_only.xml) keeps every socket on
  127.0.0.1 with the default range, but not with ``LOCALHOST`` (rmw_fastrtps adds transports
  of its own); the set-up docs/security.md documents is run as written.

Strangers run in subprocesses with their own environment (``python test_security.py probe``),
because rcl reads the ROS_* variables once per process.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import rclpy

from helpers.params import DEFAULT_PARAMS, write_params
from helpers.processes import node_argv, stop
from helpers.releases import release
from hump_predictor.checks import InputError
from hump_predictor.interface import to_message
from hump_predictor.params.config import PredictorConfig, parameters_from_file
from hump_predictor.ros.client import NodeProcess, YardClient
from hump_predictor.ros.messages import MESSAGES

ROOT = Path(__file__).resolve().parents[2]
KEYSTORE_SCRIPT = ROOT / "scripts" / "make_keystore.sh"
SECURITY_DOC = ROOT / "docs" / "security.md"
SAMPLES = 500
# every variable that changes how a participant secures itself or whom it discovers
_NETWORK_VARS = (
    "ROS_SECURITY_ENABLE",
    "ROS_SECURITY_STRATEGY",
    "ROS_SECURITY_KEYSTORE",
    "ROS_SECURITY_ENCLAVE_OVERRIDE",
    "ROS_STATIC_PEERS",
    "FASTRTPS_DEFAULT_PROFILES_FILE",
    "FASTDDS_DEFAULT_PROFILES_FILE",
)


KEYLESS = {"HUMP_PREDICTOR_SIGNING_KEY": "", "HUMP_PREDICTOR_TRUSTED_KEYS": ""}
"""A stranger holds none of the yard's message-authentication keys."""
PROFILE = ROOT / "config" / "loopback_only.xml"


def clean_env(**overrides: str) -> dict[str, str]:
    """This process's environment without security/discovery settings, plus ``overrides``."""
    env = {k: v for k, v in os.environ.items() if k not in _NETWORK_VARS}
    env.update(overrides)
    return env


def stranger_env(**overrides: str) -> dict[str, str]:
    """:func:`clean_env` without the yard's keys: a stranger's environment."""
    return clean_env(**KEYLESS, **overrides)


class Probe:
    """A probe participant in its own process (``python test_security.py probe``)."""

    def __init__(
        self,
        env: dict[str, str],
        cut_id: str,
        sequence: int,
        batches: list[dict],
        wait_s: float,
        prefix: list[str] | None = None,
        transitions: tuple[str, ...] = (),
    ) -> None:
        cmd = [
            *(prefix or []),
            sys.executable,
            str(Path(__file__).resolve()),
            "probe",
            "--cut-id",
            cut_id,
            "--sequence",
            str(sequence),
            "--wait-s",
            str(wait_s),
            *[arg for batch in batches for arg in ("--set", json.dumps(batch))],
            *[arg for label in transitions for arg in ("--transition", label)],
        ]
        # the probe imports the test helpers, found on test/ as under pytest
        path = os.pathsep.join(p for p in (str(ROOT / "test"), env.get("PYTHONPATH")) if p)
        self.proc = subprocess.Popen(
            cmd,
            env={**env, "PYTHONPATH": path},
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )

    def report(self, timeout_s: float = 60.0) -> dict:
        """Wait for the probe and return its JSON report; the probe never outlives this."""
        try:
            out, err = self.proc.communicate(timeout=timeout_s)
        finally:
            if self.proc.poll() is None:
                self.proc.kill()
                self.proc.communicate()
        assert self.proc.returncode == 0, err
        return json.loads(out.strip().splitlines()[-1])

    def kill(self) -> None:
        """Stop the probe if it still runs."""
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.communicate()


def run_probe(*args: object, **kwargs: object) -> dict:
    return Probe(*args, **kwargs).report()


def wait_active(log: Path, proc: subprocess.Popen, timeout_s: float = 30.0) -> float:
    """Wait until the node's log says it is active; returns that time [s since epoch]."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and proc.poll() is None:
        found = re.search(r"\[(\d+\.\d+)\] \[hump_predictor\]: active", log.read_text())
        if found:
            return float(found.group(1))
        time.sleep(0.05)
    raise AssertionError(f"the node did not come up active:\n{log.read_text()}")


def seen(client: YardClient, cut_id: str) -> bool:
    return any(e.cut_id == cut_id for e in client.envelopes)


# -- fixtures ----------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def keystore(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A complete keystore made by scripts/make_keystore.sh for this run's domain."""
    if shutil.which("openssl") is None or shutil.which("bash") is None:
        pytest.skip("needs bash and openssl (apt-get install openssl)")
    path = tmp_path_factory.mktemp("sec") / "keystore"
    out = subprocess.run(
        ["bash", str(KEYSTORE_SCRIPT), str(path), "--domain", os.environ["ROS_DOMAIN_ID"]],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr
    assert "keystore ready" in out.stdout
    return path


@pytest.fixture
def start_node(ros, tmp_path: Path):
    """start_node(overrides) -> observer: the node in its own process, and a client on its
    domain (call ``observer.wait_for_node()``); both are stopped afterwards."""
    started: list[tuple[NodeProcess, YardClient]] = []

    def start(overrides: dict[str, object]) -> YardClient:
        params = write_params(
            tmp_path / f"params{len(started)}.yaml", {"ensemble.samples": SAMPLES, **overrides}
        )
        process = NodeProcess(params)
        observer = YardClient("observer")
        started.append((process, observer))
        return observer

    yield start
    for process, observer in started:
        observer.close()
        code, output = process.stop()
        assert code == 0 and "Traceback" not in output, output


# -- DDS-Security is not in the wheels ---------------------------------------------------------
def test_the_wheels_fast_dds_is_built_without_dds_security() -> None:
    config_h = Path(sys.prefix) / "include" / "fastrtps" / "config.h"
    library = Path(sys.prefix) / "lib" / "libfastrtps.so"
    if not config_h.exists() or not library.exists():
        pytest.skip("Fast DDS does not come from the PyPI wheels here")
    assert re.search(r"#define HAVE_SECURITY 0\b", config_h.read_text())
    data = library.resolve().read_bytes()
    # the builtin plugins' names are compiled in only with -DSECURITY=ON ...
    for plugin in (
        b"builtin.PKI-DH",
        b"builtin.Access-Permissions",
        b"builtin.AES-GCM-GMAC",
        b"DDS:Auth:PKI-DH",
        b"DDS:Crypto:AES-GCM-GMAC",
    ):
        assert plugin not in data, plugin
    # ... and these warnings only without it (the #else of HAVE_SECURITY)
    assert b"Received PID_IDENTITY_TOKEN but security is disabled" in data


def test_the_keystore_script_writes_the_sros2_layout(keystore: Path) -> None:
    ca = keystore / "public" / "ca.cert.pem"
    assert (keystore / "private" / "ca.key.pem").stat().st_mode & 0o077 == 0
    files = (
        "cert.pem",
        "key.pem",
        "identity_ca.cert.pem",
        "permissions_ca.cert.pem",
        "governance.p7s",
        "permissions.p7s",
        "permissions.xml",
    )
    for enclave in ("hump_predictor", "yard_client", "display", "release_source"):
        folder = keystore / "enclaves" / enclave
        for name in files:
            assert (folder / name).is_file(), folder / name
        cert = subprocess.run(
            [
                "openssl",
                "x509",
                "-in",
                str(folder / "cert.pem"),
                "-noout",
                "-subject",
                "-nameopt",
                "RFC2253",
            ],
            capture_output=True,
            text=True,
            check=True,
        )
        assert cert.stdout.strip() == f"subject=CN=/{enclave}"
        verify = subprocess.run(
            ["openssl", "verify", "-CAfile", str(ca), str(folder / "cert.pem")],
            capture_output=True,
            text=True,
        )
        assert verify.returncode == 0, verify.stderr
        for signed in ("governance.p7s", "permissions.p7s"):
            check = subprocess.run(
                [
                    "openssl",
                    "smime",
                    "-verify",
                    "-text",
                    "-in",
                    str(folder / signed),
                    "-CAfile",
                    str(ca),
                ],
                capture_output=True,
                text=True,
            )
            assert check.returncode == 0, (signed, check.stderr)
            assert "<dds" in check.stdout
    grants = {
        e: (keystore / "enclaves" / e / "permissions.xml").read_text()
        for e in ("hump_predictor", "yard_client", "display")
    }

    def section(text: str, kind: str) -> str:
        return text.split(f"<{kind}>")[1].split(f"</{kind}>")[0]

    node_sub = section(grants["hump_predictor"], "subscribe")
    assert "<topic>rt/release</topic>" in node_sub
    assert "<topic>rt/track_occupancy</topic>" in node_sub
    assert "<topic>rq/hump_predictor/set_parametersRequest</topic>" in node_sub
    assert "<topic>rt/envelope</topic>" in section(grants["hump_predictor"], "publish")
    assert "<topic>rt/release</topic>" in section(grants["yard_client"], "publish")
    assert "<topic>rt/track_occupancy</topic>" in section(grants["yard_client"], "publish")
    assert "<topic>rq/hump_predictor/set_parametersRequest</topic>" in section(
        grants["yard_client"], "publish"
    )
    assert "rt/release" not in grants["display"]  # a display can neither publish nor call
    assert "rq/hump_predictor/" not in grants["display"]
    assert "<default>DENY</default>" in grants["display"]
    governance = (keystore / "enclaves" / "governance.xml").read_text()
    assert "<allow_unauthenticated_participants>false" in governance
    assert "<enable_discovery_protection>true" in governance


@pytest.mark.parametrize(
    ("strategy", "enclave", "fragment"),
    [
        (
            "Enforce",
            "/hump_predictor",
            "This Fast DDS version doesn't have the security libraries",
        ),
        (
            "Permissive",
            "/hump_predictor",
            "This Fast DDS version doesn't have the security libraries",
        ),
        ("Enforce", "/nobody", "SECURITY ERROR: directory"),
    ],
)
def test_a_secured_node_cannot_start_on_these_wheels(
    keystore: Path, tmp_path: Path, strategy: str, enclave: str, fragment: str
) -> None:
    params = write_params(tmp_path / "params.yaml", {"ensemble.samples": SAMPLES})
    env = clean_env(
        ROS_SECURITY_ENABLE="true",
        ROS_SECURITY_STRATEGY=strategy,
        ROS_SECURITY_KEYSTORE=str(keystore),
    )
    out = subprocess.run(
        node_argv(params, "--enclave", enclave),
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode != 0
    assert fragment in out.stderr
    assert "active" not in out.stdout + out.stderr


def test_permissive_without_an_enclave_runs_unsecured(keystore: Path, tmp_path: Path) -> None:
    """The trap: with Permissive, a missing enclave silently means no security at all."""
    params = write_params(tmp_path / "params.yaml", {"ensemble.samples": SAMPLES})
    env = clean_env(
        ROS_SECURITY_ENABLE="true",
        ROS_SECURITY_STRATEGY="Permissive",
        ROS_SECURITY_KEYSTORE=str(keystore),
    )
    log = tmp_path / "node.log"
    with log.open("w") as sink:
        proc = subprocess.Popen(
            node_argv(params, "--enclave", "/nobody"),
            env=env,
            stdout=sink,
            stderr=subprocess.STDOUT,
        )
        try:
            assert wait_active(log, proc) > 0
            assert proc.poll() is None
            assert "SECURITY ERROR" in log.read_text()  # rcl's note, hidden in a warning
        finally:
            stop(proc, signal.SIGINT, 15.0)


# -- without DDS-Security: what a stranger on the domain can do -----------------------------------
def test_the_calibration_lock_refuses_changes_not_repeats() -> None:
    locked = PredictorConfig.from_parameters(parameters_from_file(DEFAULT_PARAMS))
    assert locked.calibration.locked is True  # the shipped default: see docs/security.md
    base = PredictorConfig.from_parameters({**locked.values, "calibration.locked": False})
    for change in (
        {"calibration.active_season": "winter"},
        {"calibration.summer.loaded_resistance_mean_permille": 1.4},
        {"calibration.summer.calibration_id": "forged"},
        {"calibration.unknown_loaded_share": 0.9},
        {"calibration.file": "/tmp/season.yaml"},
        {"ensemble.samples": 600, "calibration.active_season": "autumn"},
    ):
        with pytest.raises(InputError, match="calibration is locked"):
            locked.updated(change)
        assert base.updated(change).values != base.values  # unlocked, each one is accepted
    with pytest.raises(InputError, match="read-only"):
        locked.updated({"calibration.locked": False})
    same = locked.updated({"calibration.active_season": "summer", "ensemble.samples": 600})
    assert same.calibration.active.season == "summer" and same.ensemble.samples == 600


@pytest.mark.parametrize("locked", [False, True])
def test_a_stranger_on_the_domain_and_the_calibration_lock(
    start_node, tmp_path: Path, locked: bool
) -> None:
    observer = start_node({"calibration.locked": locked})
    season = tmp_path / "winter.yaml"
    season.write_text(
        "season: winter\ncalibration_id: stranger-winter\n"
        "empty: {resistance_mean_permille: 9.0, resistance_std_permille: 1.0}\n"
        "loaded: {resistance_mean_permille: 9.0, resistance_std_permille: 1.0}\n"
    )
    batches = [
        {"calibration.active_season": "winter"},
        {"calibration.file": str(season)},
        {"calibration.file": "/nonexistent/probe.yaml"},
        {"calibration.locked": not locked},
        {"ensemble.samples": SAMPLES + 1},
    ]
    stranger = Probe(
        stranger_env(), "STRANGER1", 500, batches, wait_s=20.0, transitions=("deactivate",)
    )
    try:
        # not wait_for_node(): the stranger may deactivate the node before it is asked
        assert observer.spin_until(
            lambda: (
                observer.get_state.service_is_ready()
                and observer.release_pub.get_subscription_count() > 0
            ),
            30.0,
        )
        report = stranger.report()
    finally:
        stranger.kill()
    assert report["matched"] and report["service_ready"]
    # its unsigned release is refused (issue 16): no envelope, to it or to the yard
    assert not report["own_envelope"]
    assert not seen(observer, "STRANGER1")
    active, from_file, probe_file, lock, samples = report["results"]
    assert not lock["successful"] and "read-only" in lock["reason"]
    assert samples["successful"]  # only calibration.* is locked
    # and it can stop the node: nothing but DDS-Security can refuse a lifecycle transition
    assert report["transitions"] == [True]
    assert observer.state() == "inactive"
    assert observer.transition("activate")
    if locked:
        for result in (active, from_file, probe_file):
            assert not result["successful"]
            assert "calibration is locked" in result["reason"]
        assert "readable YAML file" not in probe_file["reason"]  # the file was not even read
        mine = observer.set_parameters({"calibration.active_season": "winter"})
        assert not mine.successful and "calibration is locked" in mine.reason  # nobody may
    else:
        assert active["successful"] and from_file["successful"]
        assert not probe_file["successful"] and "readable YAML file" in probe_file["reason"]
    values = observer.parameters(
        ["calibration.active_season", "calibration.winter.calibration_id", "ensemble.samples"]
    )
    assert values["ensemble.samples"] == SAMPLES + 1
    assert values["calibration.active_season"] == ("summer" if locked else "winter")
    assert values["calibration.winter.calibration_id"] == (
        "default-winter" if locked else "stranger-winter"
    )
    # the stranger sent sequence 500 first, unsigned: it took nothing from the genuine
    # release with that number (before issue 16 it did: that release was refused)
    observer.release_pub.publish(
        to_message(release(500, time.time(), cut_id="GENUINE500"), MESSAGES)
    )
    observer.release_pub.publish(
        to_message(release(501, time.time(), cut_id="GENUINE501"), MESSAGES)
    )
    assert observer.spin_until(lambda: seen(observer, "GENUINE501"), 10.0)
    assert seen(observer, "GENUINE500")
    assert not seen(observer, "STRANGER1")
    last = next(e for e in observer.envelopes if e.cut_id == "GENUINE501")
    assert last.calibration_id == ("default-summer" if locked else "stranger-winter")


def test_a_participant_on_another_domain_cannot_reach_the_node(start_node) -> None:
    observer = start_node({"calibration.locked": True})
    observer.wait_for_node()
    other = str(102 + os.getpid() % 100)  # conftest's domains are 1..101
    assert other != os.environ["ROS_DOMAIN_ID"]
    report = run_probe(
        stranger_env(ROS_DOMAIN_ID=other),
        "FARAWAY1",
        700,
        [{"ensemble.samples": SAMPLES + 7}],
        wait_s=2.5,
    )
    assert not report["matched"] and not report["service_ready"]
    assert not report["own_envelope"] and report["envelope_cut_ids"] == []
    assert "not available" in report["results"][0]["error"]
    observer.release_pub.publish(to_message(release(701, time.time(), cut_id="HOME701"), MESSAGES))
    assert observer.spin_until(lambda: seen(observer, "HOME701"), 10.0)  # the node is up
    assert not seen(observer, "FARAWAY1")
    assert observer.parameters(["ensemble.samples"]) == {"ensemble.samples": SAMPLES}


# -- another host: the discovery ranges versus the loopback-only profile -----------------------
def documented_setup() -> dict[str, str]:
    """The environment docs/security.md tells every yard process to use (its ``export``
    lines beside FASTRTPS_DEFAULT_PROFILES_FILE), with the shipped profile's path and without
    the placeholder ROS_DOMAIN_ID; the doc's XML, if it shows one, must be the shipped file."""
    text = SECURITY_DOC.read_text()
    blocks = re.findall(r"```xml\n(.*?)```", text, re.S)
    for block in blocks:
        if 'profile_name="loopback_only"' in block:
            assert block == PROFILE.read_text(), "docs/security.md shows another profile"
    shell = [b for b in re.findall(r"```sh\n(.*?)```", text, re.S) if "PROFILES_FILE" in b]
    assert len(shell) == 1, "docs/security.md must give the loopback-only set-up once"
    env: dict[str, str] = {}
    for line in shell[0].splitlines():
        if line.startswith("export "):
            env.update(w.split("=", 1) for w in line.split()[1:] if "=" in w)
    env.pop("ROS_DOMAIN_ID", None)
    assert "FASTRTPS_DEFAULT_PROFILES_FILE" in env
    env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(PROFILE)
    return env


def udp_sockets(prefix: list[str]) -> list[str]:
    """The local addresses of the UDP sockets of python processes (``ss -ulpn``)."""
    out = subprocess.run([*prefix, "ss", "-ulpn"], capture_output=True, text=True, check=True)
    return sorted({line.split()[3] for line in out.stdout.splitlines()[1:] if "python" in line})


def loopback_only(sockets: list[str]) -> bool:
    """Every socket on 127.0.0.1, or on the discovery multicast group (joined on lo)."""
    return bool(sockets) and all(a.startswith(("127.0.0.1:", "239.255.0.1:")) for a in sockets)


class Hosts:
    """Two network namespaces joined by a veth pair: the yard host and a stranger's host."""

    YARD_IP, STRANGER_IP = "10.213.7.1", "10.213.7.2"

    def __init__(self) -> None:
        tag = f"hp{os.getpid() % 100000}"
        self.yard, self.stranger = f"{tag}y", f"{tag}s"
        self.ok = True
        steps = [
            ["ip", "netns", "add", self.yard],
            ["ip", "netns", "add", self.stranger],
            [
                "ip",
                "link",
                "add",
                f"{tag}a",
                "netns",
                self.yard,
                "type",
                "veth",
                "peer",
                "name",
                f"{tag}b",
                "netns",
                self.stranger,
            ],
            ["ip", "-n", self.yard, "addr", "add", f"{self.YARD_IP}/24", "dev", f"{tag}a"],
            ["ip", "-n", self.stranger, "addr", "add", f"{self.STRANGER_IP}/24", "dev", f"{tag}b"],
            ["ip", "-n", self.yard, "link", "set", f"{tag}a", "up"],
            ["ip", "-n", self.stranger, "link", "set", f"{tag}b", "up"],
            ["ip", "-n", self.yard, "link", "set", "lo", "up"],
            ["ip", "-n", self.stranger, "link", "set", "lo", "up"],
        ]
        for step in steps:
            if subprocess.run(step, capture_output=True).returncode != 0:
                self.ok = False
                return

    def on_yard(self) -> list[str]:
        return ["ip", "netns", "exec", self.yard]

    def on_stranger(self) -> list[str]:
        # its own hostname and /dev/shm too, so that Fast DDS cannot use shared memory
        return [
            "ip",
            "netns",
            "exec",
            self.stranger,
            "unshare",
            "--uts",
            "--mount",
            "sh",
            "-c",
            'hostname stranger-host && mount -t tmpfs tmpfs /dev/shm && exec "$@"',
            "sh",
        ]

    def close(self) -> None:
        for name in (self.yard, self.stranger):
            subprocess.run(["ip", "netns", "del", name], capture_output=True)


@pytest.fixture
def hosts():
    if os.geteuid() != 0 or not all(shutil.which(t) for t in ("ip", "unshare")):
        pytest.skip("needs root, iproute2 and unshare for network namespaces")
    pair = Hosts()
    try:
        if not pair.ok:
            pytest.skip("network namespaces are not available here")
        yield pair
    finally:
        pair.close()


RANGES = ("LOCALHOST", "SUBNET", "SYSTEM_DEFAULT", "OFF", None)
"""Every ROS_AUTOMATIC_DISCOVERY_RANGE setting (None: unset)."""


@pytest.mark.parametrize(
    ("setup", "node_range"),
    [
        ("no_profile", "LOCALHOST"),
        *(("profile", r) for r in RANGES),
        ("documented", None),
    ],
    ids=[
        "localhost_range",
        *(f"profile-{r or 'unset'}" for r in RANGES),
        "documented_setup",
    ],
)
def test_a_stranger_on_another_host(
    hosts: Hosts, tmp_path: Path, setup: str, node_range: str | None
) -> None:
    """The node on the yard host; a stranger on another host that names the yard host as
    its static peer (with no yard keys); a client on the yard host with the node's set-up."""
    if setup == "documented":
        env = clean_env(**documented_setup())
    else:
        env = clean_env()
        env.pop("ROS_AUTOMATIC_DISCOVERY_RANGE", None)
        if node_range is not None:
            env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = node_range
        if setup == "profile":
            env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(PROFILE)
    params = write_params(tmp_path / "params.yaml", {"ensemble.samples": SAMPLES})
    log = tmp_path / "node.log"
    with log.open("w") as sink:
        node = subprocess.Popen(
            [*hosts.on_yard(), *node_argv(params)],
            env=env,
            stdout=sink,
            stderr=subprocess.STDOUT,
        )
        try:
            active_at = wait_active(log, node)
            sockets = udp_sockets(hosts.on_yard())
            # the stranger knows the yard host's address and names it as its static peer
            stranger = run_probe(
                stranger_env(
                    ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_STATIC_PEERS=hosts.YARD_IP
                ),
                "REMOTE1",
                900,
                [{"ensemble.samples": 901}],
                wait_s=20.0 if setup == "no_profile" else 8.0,
                prefix=hosts.on_stranger(),
            )
            # a client on the yard host, started afterwards, with the node's environment
            local = run_probe(env, "LOCAL1", 950, [], wait_s=20.0, prefix=hosts.on_yard())
        finally:
            stop(node, signal.SIGINT, 15.0)
    assert not stranger["own_envelope"]  # never: it has no keys (issue 16)
    assert "REMOTE1" not in local["envelope_cut_ids"]
    if setup == "no_profile":  # LOCALHOST alone: the remote stranger reaches the node
        assert not loopback_only(sockets), sockets
        assert stranger["matched"] and stranger["service_ready"]
        assert stranger["results"][0]["successful"]  # and changes its parameters
        return
    if node_range == "OFF":  # no discovery at all, not even on the host
        assert loopback_only(sockets), sockets
        assert not stranger["matched"] and not local["matched"]
        return
    assert local["matched"] and local["own_envelope"]
    if node_range == "LOCALHOST":
        # the trap: rmw_fastrtps adds UDP and shared-memory transports of its own beside the
        # profile's, and the node listens on 0.0.0.0 and the host's address again
        assert not loopback_only(sockets), sockets
        return
    assert loopback_only(sockets), sockets
    assert stranger["wait_ended"] - active_at > 2.5  # the node was up all along
    assert not stranger["matched"] and not stranger["service_ready"]
    assert "not available" in stranger["results"][0]["error"]


# -- the probe participant (run as a script) ---------------------------------------------------
def probe(argv: list[str]) -> int:
    """Publish one release, try the parameter batches, print a JSON report on the last line."""
    parser = argparse.ArgumentParser(prog="test_security.py probe")
    parser.add_argument("--cut-id", required=True)
    parser.add_argument("--sequence", type=int, required=True)
    parser.add_argument(
        "--wait-s", type=float, default=5.0, help="how long to wait for the node to match [s]"
    )
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        type=json.loads,
        help="a JSON object: one atomic set_parameters batch",
    )
    parser.add_argument(
        "--transition",
        action="append",
        default=[],
        help="a lifecycle transition to ask for, after the batches",
    )
    args = parser.parse_args(argv)
    rclpy.init()
    client = YardClient("probe")
    try:
        client.spin_until(
            lambda: (
                client.release_pub.get_subscription_count() > 0
                and client.set_atomic.service_is_ready()
            ),
            args.wait_s,
        )
        report = {
            "matched": client.release_pub.get_subscription_count() > 0,
            "service_ready": client.set_atomic.service_is_ready(),
            "wait_ended": time.time(),
        }
        client.release_pub.publish(
            to_message(release(args.sequence, time.time(), cut_id=args.cut_id), MESSAGES)
        )
        report["own_envelope"] = client.spin_until(
            lambda: seen(client, args.cut_id), args.wait_s if report["matched"] else 0.3
        )
        results = []
        for batch in args.set:
            if not client.set_atomic.wait_for_service(timeout_sec=0.2):
                results.append({"error": f"{client.set_atomic.srv_name} not available"})
                continue
            try:
                result = client.set_parameters(batch, atomic=True)
                results.append({"successful": result.successful, "reason": result.reason})
            except TimeoutError as err:
                results.append({"error": str(err)})
        report["results"] = results
        report["transitions"] = [
            client.transition(label) if report["service_ready"] else None
            for label in args.transition
        ]
        client.spin_for(0.3)
        report["envelope_cut_ids"] = sorted({e.cut_id for e in client.envelopes})
    finally:
        client.close()
        rclpy.try_shutdown()
    print(json.dumps(report))
    return 0


if __name__ == "__main__":
    if sys.argv[1:2] != ["probe"]:
        sys.exit("usage: test_security.py probe --cut-id ID --sequence N [--set JSON ...]")
    sys.exit(probe(sys.argv[2:]))

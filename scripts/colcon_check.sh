#!/usr/bin/env bash
# scripts/colcon_check.sh - the README's colcon path, run for real (issue 17).
#
#   bash scripts/colcon_check.sh [WORKSPACE]
#
# Builds hump_predictor_msgs and hump_predictor with colcon (from PyPI, pinned in
# requirements/colcon.txt) on top of the ROS 2 Jazzy wheels in .venv, in WORKSPACE (default: a
# new temporary folder), then starts hump_predictor_node from the colcon install space and
# waits for one envelope.  test/dds/test_colcon.py runs this script; the README quotes its
# commands, so what the README says is what is tested.  Exit status 0 only if an envelope came.

set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${HUMP_VENV:-$ROOT/.venv}"
TOOLS="$ROOT/build/colcon-tools"
WS="${1:-$(mktemp -d -t hump_ws.XXXXXX)}"
say() { printf '[colcon-check] %s\n' "$*"; }

# colcon beside .venv, not in it: colcon-core 0.21.3 needs setuptools<80, .venv has 84.2.1.
stamp="$(sha256sum "$ROOT/requirements/colcon.txt" | cut -d' ' -f1)"
if [[ "$(cat "$TOOLS/.stamp" 2>/dev/null)" != "$stamp" ]]; then
    say "installing colcon (requirements/colcon.txt) into $TOOLS"
    rm -rf "$TOOLS"
    "$VENV/bin/python" -m pip install --quiet --no-deps --target "$TOOLS" \
        -r "$ROOT/requirements/colcon.txt" 2>&1 | { grep -v "is ignored: it is neither" || true; }
    printf '%s\n' "$stamp" > "$TOOLS/.stamp"
fi

# The workspace: src/ holds the repository (a clone; here a copy of this working tree) and
# a link to its interface package, so colcon finds both.
say "workspace $WS"
mkdir -p "$WS/src/hump_predictor"
(cd "$ROOT" && git ls-files -z --cached --others --exclude-standard |
    xargs -0 -I{} sh -c 'test -e "$1" && echo "$1"' _ {} | tar -cf - -T - ) |
    tar -xf - -C "$WS/src/hump_predictor"
ln -sfn hump_predictor/msg_defs "$WS/src/hump_predictor_msgs"

# --- the README's commands (## Building in a real ROS 2 workspace, "On the PyPI wheels"):
# between the BEGIN and END lines, verbatim (test/unit/test_colcon_readme.py checks it).
cd "$WS"
start=$SECONDS
# BEGIN README: colcon build
PATH="$VENV/bin:$PATH" AMENT_PREFIX_PATH="$VENV" CMAKE_PREFIX_PATH="$VENV" \
    PYTHONPATH="$TOOLS" "$VENV/bin/python" -m colcon build \
    --cmake-args -DPython3_EXECUTABLE="$VENV/bin/python" -DBUILD_TESTING=OFF
# END README: colcon build
say "colcon build took $((SECONDS - start)) s"

set +u  # setup.bash reads unset variables
# BEGIN README: run from the install space
. install/setup.bash
NODE=install/hump_predictor/lib/hump_predictor/hump_predictor_node
# END README: run from the install space
set -u
[[ -x "$NODE" ]] || { say "ERROR: $NODE is missing"; exit 1; }
# The node must run the code of the install space, not the editable install in .venv.
where="$("$VENV/bin/python" -c 'import hump_predictor; print(hump_predictor.__file__)')"
[[ "$where" == "$WS/install/"* ]] || { say "ERROR: hump_predictor comes from $where"; exit 1; }
say "the node runs $NODE on $(head -n1 "$NODE" | cut -c3-), hump_predictor from $where"

# The explicit unauthenticated mode, so the check needs no key files (a yard names its
# security.trusted_keys_file and security.signing_key_file in its parameter file instead).
"$NODE" --ros-args -p security.require_authentication:=false > "$WS/node.log" 2>&1 &
node_pid=$!
trap 'kill -INT $node_pid 2>/dev/null; wait $node_pid 2>/dev/null || true' EXIT
# The yard's side: one release, and the node's envelope for it.  The probe checks that the
# node answering is the one from the install space (its module path lies under install/).
"$VENV/bin/python" - "$WS" <<'EOF'
import sys
import rclpy
from hump_predictor.ros.client import YardClient
from hump_predictor.interface import envelope_from_msg, to_message
from hump_predictor.ros.messages import MESSAGES
from hump_predictor.physics.inputs import Loading
from hump_predictor.service.events import Release
import time

rclpy.init()
client = YardClient("colcon_check", signing_key="", trusted_keys="")
try:
    client.wait_for_node(timeout_s=60.0)
    release = Release(
        stamp_s=time.time(), cut_id="colcon-1", sequence=1, speed_mps=1.5, mass_kg=60_000.0,
        wagon_count=1, loading=Loading.LOADED, destination_track="1",
    )
    client.release_pub.publish(to_message(release, MESSAGES))
    if not client.spin_until(lambda: bool(client.envelopes), timeout_s=60.0):
        print(open(sys.argv[1] + "/node.log").read(), file=sys.stderr)
        sys.exit("[colcon-check] ERROR: no envelope from the node of the install space")
    env = envelope_from_msg(client.envelopes[0])
    print(f"[colcon-check] envelope {env.cut_id} to track {env.destination_track}: coupling "
          f"speed P50 {env.speed_mps[1, -1]:.2f} m/s at {env.coupling_chainage_m:.0f} m")
finally:
    client.close()
    rclpy.try_shutdown()
EOF
say "OK: built with colcon and got an envelope from $NODE"

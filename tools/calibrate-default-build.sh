#!/bin/sh
# Regenerate the calibration files of the default simulated robot (build 2001) that ship in
# kerberos/defaults/ and that `kerberos sim` gives the stack (kerberos/sim/team_calibration.py).
# They are made as a team makes its robot's: the project's own calibration commands on images the
# hall renders through its true cameras, in a workshop hall (sim.seed 2001, not the default match's
# hall). tests/sim/test_team_calibration.py holds the shipped files to what these commands give.
#
#   tools/calibrate-default-build.sh          (from a checkout; about 20 s)
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
out="$root/kerberos/defaults"
cfg=$(mktemp --suffix=.toml)
trap 'rm -f "$cfg"' EXIT
printf '[sim]\nrobot_seed = 2001\ntolerances = true\nseed = 2001\n' > "$cfg"
k() { PYTHONPATH="$root${PYTHONPATH:+:$PYTHONPATH}" python3 -m kerberos "$@"; }
k calibrate stereo --sim --config "$cfg" --pairs 24 --out "$out/build2001-stereo.json"
k calibrate fisheye --sim --config "$cfg" --views 160 --model opencv --out "$out/build2001-fisheye.json"

#!/usr/bin/env bash
# The wheel installs anywhere: build it from this checkout, install it into a fresh venv outside the
# checkout, and run the commands a new user starts with from another directory.
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
python3 -m pip wheel --quiet --no-deps -w "$work/dist" "$repo" 2>/dev/null
python3 -m venv "$work/venv"
"$work/venv/bin/python" -m pip install --quiet "$work"/dist/stewart_twin-*.whl >"$work/pip.log" 2>&1 \
  || { cat "$work/pip.log" >&2; exit 1; }
cd "$work"
bin="$work/venv/bin/stewart-twin"
listed="$("$bin" scenarios)"
for name in nose_low nose_high bank_nose_low bank_nose_high; do
  grep -q "^$name " <<<"$listed" || { echo "check_wheel: scenario $name not listed" >&2; exit 1; }
done
"$bin" run nose_low --washout mpc --duration-s 5 --out "$work/run" --no-png --no-rrd >/dev/null
test -s "$work/run/metrics.json" || { echo "check_wheel: run wrote no metrics.json" >&2; exit 1; }
"$bin" compare --help >/dev/null
"$bin" sweep --help >/dev/null
"$work/venv/bin/python" -c "
from stewart_twin.batch.spec import load_spec
from stewart_twin.cli.sweep import resolve_spec
assert all(len(load_spec(resolve_spec(n)).flights) >= 100 for n in ('train', 'test'))
" || { echo "check_wheel: bundled sweep populations not found" >&2; exit 1; }
echo "check_wheel: wheel installed outside the checkout; scenarios, run, compare --help, sweep \
--help and the bundled sweep populations work"

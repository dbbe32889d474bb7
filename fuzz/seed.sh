#!/usr/bin/env bash
# Builds the seed corpora of the fuzz targets under fuzz/seeds/ (git-ignored) from the
# project's own scenario files, plus a few hand-written edge cases. Run from anywhere.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$here/.."
seeds="$here/seeds"
rm -rf "$seeds"
mkdir -p "$seeds/scenario_load" "$seeds/field_path" "$seeds/controller_update"

# scenario_load: every scenario of the repository and `gantry example`'s output.
for f in "$root"/scenarios/*.toml "$root"/scenarios/*/*.toml; do
    cp "$f" "$seeds/scenario_load/$(basename "$(dirname "$f")")-$(basename "$f")"
done
cp "$root/crates/gantry-cli/src/example.toml" "$seeds/scenario_load/example.toml"
printf '' >"$seeds/scenario_load/empty.toml"
printf 'duration_s = -1.0\n' >"$seeds/scenario_load/bad-duration.toml"
printf '[plant]\nm1_kg = "heavy"\n' >"$seeds/scenario_load/bad-type.toml"
printf '[controller]\nkind = "arscr"\n[controller.arscr]\nxi_min = [25.0, 25.0, 6.0]\n' \
    >"$seeds/scenario_load/bad-xi.toml"
# Very long lines (past column 65 536): valid, and with an error far to the right.
python3 - "$seeds/scenario_load" <<'PY'
import sys, os
d = sys.argv[1]
pad = " " * 70000
open(os.path.join(d, "long-line-valid.toml"), "w").write(pad + "duration_s = 20.0\n")
open(os.path.join(d, "long-line-name.toml"), "w").write('name = "' + "n" * 70000 + '"\nduration_s = 5.0\n')
open(os.path.join(d, "long-line-array.toml"), "w").write(
    "[output]\nsteady_window_s = [" + "1.0, " * 15000 + "2.0]\n")
PY

# field_path: the path, a NUL byte, a little-endian u32 offset, then the TOML source.
python3 - "$seeds/field_path" "$root" <<'PY'
import sys, os, glob
d, root = sys.argv[1], sys.argv[2]
paths = ["controller.arscr.xi_min[2]", "disturbance.motor1.after_n", "extra[1].nested[1].y[0]",
         "plant", "", "a[18446744073709551616]", "a..b[[1]", "output.steady_window_s[1]"]
srcs = [open(f, "rb").read() for f in sorted(glob.glob(os.path.join(root, "scenarios", "*.toml")))]
for i, p in enumerate(paths):
    src = srcs[i % len(srcs)]
    data = p.encode() + b"\x00" + (37 * i).to_bytes(4, "little") + src
    open(os.path.join(d, f"seed-{i}"), "wb").write(data)
PY

# controller_update: random bytes are as good as anything for `arbitrary`.
for i in 0 1 2 3 4 5 6 7; do
    head -c 4096 /dev/urandom >"$seeds/controller_update/random-$i"
done
echo "seeds in $seeds"

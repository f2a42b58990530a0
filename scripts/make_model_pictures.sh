#!/usr/bin/env bash
# Pictures of trained models on real test-split references (identities never seen in training),
# for the README and docs/results.md:
#
#   docs/images/<name>_test_sheet.png       contact sheet: per reference, 3 samples over 400 frames,
#                                           frame 0 (the first column) is the reference itself
#   docs/images/<name>_test.gif             the first reference's 3 samples side by side, 400 frames
#   docs/images/<name>_test_motion_map.png  motion maps of the same samples (paper Figure 3 style)
#
#   scripts/make_model_pictures.sh NAME=RUNDIR [NAME=RUNDIR ...]   e.g. rnn=runs/rnn transformer=runs/tf
#
# SUHMO=path/to/suhmo (default build/suhmo); the references are frame 0 of two test tracks of
# datasets/landmarks (rows 1-3 and 4-6 of the sheet). Intermediate files go to runs/pictures/.
set -euo pipefail
trap 'echo "make_model_pictures: failed at line $LINENO" >&2' ERR
cd "$(dirname "$0")/.."
suhmo=${SUHMO:-build/suhmo}
[ -x "$suhmo" ] || { echo "make_model_pictures: $suhmo not found: run scripts/build.sh (or set SUHMO=...)" >&2; exit 1; }
[ $# -ge 1 ] || { echo "usage: scripts/make_model_pictures.sh NAME=RUNDIR [NAME=RUNDIR ...]" >&2; exit 2; }
work=runs/pictures
out=docs/images
mkdir -p "$work" "$out"
references=(datasets/landmarks/test/liveportrait_d10_00.npy datasets/landmarks/test/styletalk_src_reagan_clip1_00.npy)
for r in "${references[@]}"; do [ -f "$r" ] || { echo "make_model_pictures: missing test track $r" >&2; exit 1; }; done
for pair in "$@"; do
  name=${pair%%=*}
  run=${pair#*=}
  [[ "$name" =~ ^[a-z0-9_-]+$ && "$run" != "$pair" ]] || { echo "make_model_pictures: '$pair' is not NAME=RUNDIR" >&2; exit 2; }
  [ -d "$run" ] || { echo "make_model_pictures: $run: no such run directory" >&2; exit 1; }
  parts=()
  for i in "${!references[@]}"; do
    "$suhmo" generate --model "$run" --reference "${references[$i]}" --frames 400 --samples 3 --seed 2 --threads 1 \
      --out "$work/${name}_ref$i.npy" > /dev/null
    parts+=("$work/${name}_ref$i.npy")
  done
  # Both references' samples in one [6, 401, 68, 2] array (stdlib only: no numpy on a fresh machine).
  /usr/bin/python3 - "$work/${name}_all.npy" "${parts[@]}" <<'PY'
import ast, os, struct, sys
out, bodies, shape0, descr0, samples = sys.argv[1], [], None, None, 0
for path in sys.argv[2:]:
    b = open(path, 'rb').read()
    assert b[:6] == b'\x93NUMPY' and b[6] == 1, path
    n = struct.unpack('<H', b[8:10])[0]
    h = ast.literal_eval(b[10:10 + n].decode('latin1'))
    assert not h['fortran_order'] and len(h['shape']) == 4, path
    assert shape0 is None or (h['shape'][1:] == shape0[1:] and h['descr'] == descr0), path
    shape0, descr0 = h['shape'], h['descr']
    bodies.append(b[10 + n:])
    samples += h['shape'][0]
header = "{'descr': '%s', 'fortran_order': False, 'shape': (%d, %d, 68, 2), }" % (descr0, samples, shape0[1])
header += ' ' * (64 - (10 + len(header) + 1) % 64) + '\n'
with open(out + '.tmp', 'wb') as f:
    f.write(b'\x93NUMPY\x01\x00' + struct.pack('<H', len(header)) + header.encode('latin1') + b''.join(bodies))
os.replace(out + '.tmp', out)
PY
  "$suhmo" render --input "$work/${name}_all.npy" --out "$out/${name}_test_sheet.png" --size 96 > /dev/null
  "$suhmo" render --input "$work/${name}_ref0.npy" --out "$out/${name}_test.gif" --size 72 > /dev/null
  "$suhmo" render --input "$work/${name}_ref0.npy" --out "$out/${name}_test_motion_map.png" --size 160 --motion-map --frames 0:50 > /dev/null
  for f in "${name}_test_sheet.png" "${name}_test.gif" "${name}_test_motion_map.png"; do
    printf 'make_model_pictures: %-44s %8d bytes\n' "$out/$f" "$(stat -c %s "$out/$f")"
  done
done

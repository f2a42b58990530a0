#!/usr/bin/env bash
# Fails when a source file includes a header from a top-level folder its folder may not depend
# on, or when the folders' include graph has a cycle. The layers, lowest first:
#
#   io, autograd                 depend on nothing else in suhmo
#   nn                           autograd, io
#   losses                       autograd, nn
#   models                       autograd, nn, losses, data, io
#   data                         io
#   raster                       data
#   media, metrics               raster, data, io (metrics does not use media)
#   bench                        autograd, nn, models, losses, data, io
#   dist                         autograd, models, data, io (the only folder that calls MPI)
#   apps                         any library folder, bench and dist
#   tests, fuzz, examples        anything but apps (the tests run the suhmo binary instead); fuzz and
#                                examples not dist
#
#   scripts/check_layers.sh [REPO]     (ctest runs it as check_layers)
set -euo pipefail
cd "${1:-$(dirname "$0")/..}"

declare -A allowed=(
  [io]="" [autograd]="" [nn]="autograd io" [losses]="autograd nn data" [models]="autograd nn losses data io"
  [data]="io" [raster]="data" [media]="raster data io" [metrics]="raster data io"
  [bench]="autograd nn models losses data io"
  [dist]="autograd models data io"
  [apps]="io autograd nn losses models data raster media metrics bench dist"
  [tests]="io autograd nn losses models data raster media metrics bench dist tests"
  [fuzz]="io autograd nn losses models data raster media metrics"
  [examples]="io autograd nn losses models data raster media metrics"
)

status=0
edges=$(mktemp)
trap 'rm -f "$edges"' EXIT
while IFS=: read -r file _ line; do
  from=${file%%/*}
  header=$(sed -E 's/^[[:space:]]*#[[:space:]]*include[[:space:]]*"([^"]+)".*/\1/' <<< "$line")
  to=${header%%/*}
  [[ "$header" == */* && -v "allowed[$to]" ]] || continue  # a system or same-folder header
  [[ "$to" == "$from" ]] && continue
  echo "$from $to" >> "$edges"
  if [[ " ${allowed[$from]} " != *" $to "* ]]; then
    echo "check_layers: $file includes $header, but $from/ may not depend on $to/" >&2
    status=1
  fi
done < <(grep -rnE '^[[:space:]]*#[[:space:]]*include[[:space:]]*"' --include='*.hpp' --include='*.cpp' --include='*.h' \
           "${!allowed[@]}" 2>/dev/null || true)

# tsort reports a cycle on stderr and exits non-zero.
if ! sort -u "$edges" | tsort > /dev/null 2> "$edges.cycle"; then
  echo "check_layers: the folders' includes form a cycle:" >&2
  cat "$edges.cycle" >&2
  status=1
fi
rm -f "$edges.cycle"
[[ $status -eq 0 ]] && echo "check_layers: ok"
exit $status

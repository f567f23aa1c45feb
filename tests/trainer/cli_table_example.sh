#!/bin/sh
# Integration: `hhadp train` (few iterations) -> examples/read_table.py on its table,
# then `hhadp drive` and `hhadp evaluate --policies adp:DIR,lcs` on that directory.
# Usage: cli_table_example.sh HHADP SOURCE_DIR WORK_DIR
set -eu
HHADP=$1
SRC=$2
WORK=$3
rm -rf "$WORK"
mkdir -p "$WORK"
"$HHADP" train --scenario "$SRC/scenarios/case1.toml" --config "$SRC/scenarios/train/case1.train.toml" \
  --workers 0 --iterations 300 --out "$WORK/case1" --no-plots > "$WORK/train.log"
/usr/bin/python3 "$SRC/examples/read_table.py" "$WORK/case1/value_table.h5" --cells 3 > "$WORK/read.log"
cat "$WORK/read.log"
grep -q "^scenario   case1 (hash " "$WORK/read.log"
grep -q "^algorithm  adp, iterations 300, cells 1386000" "$WORK/read.log"
grep -q "^axis       slack .*unit s .*bins 70 .*edges \[-20, -18" "$WORK/read.log"
grep -q "^axis       speed_g1 .*unit km/h" "$WORK/read.log"
grep -q "^axis       notch_g1 .*edges \[0, 50, 70\]" "$WORK/read.log"
test "$(grep -c '^value ' "$WORK/read.log")" -eq 3
"$HHADP" drive --policy "$WORK/case1" --scenario "$SRC/scenarios/case1.toml" --model group \
  --no-plots --out "$WORK/drive" > "$WORK/drive.log"
grep -q "^fallbacks " "$WORK/drive.log"
test -s "$WORK/drive/trajectory.csv"
# A table refuses another scenario with a one-line error and exit code 2.
set +e
"$HHADP" drive --policy "$WORK/case1" --scenario "$SRC/scenarios/case2.toml" --no-plots \
  --out "$WORK/drive2" 2> "$WORK/mismatch.log"
rc=$?
set -e
test "$rc" -eq 2
grep -q "learned for scenario 'case1'" "$WORK/mismatch.log"
"$HHADP" evaluate --scenario "$SRC/scenarios/case1.toml" --policies "adp:$WORK/case1,lcs" --runs 2 \
  --no-plots --out "$WORK/eval" > "$WORK/eval.log"
grep -q "adp" "$WORK/eval/evaluation.csv"
echo "cli_table_example: ok"

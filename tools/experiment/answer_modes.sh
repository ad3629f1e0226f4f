#!/bin/sh
# The paper's experiment (in process) at 5 ms and 1 ms, answering on arrival and ahead, then
# the side-by-side table of tools/experiment/answer_modes.py. Usage: answer_modes.sh [DIR]
set -eu
here=$(cd "$(dirname "$0")" && pwd)
out=${1:-target/answer-modes}
mkdir -p "$out"
cargo build --release -p dq-lab
for dt in 0.005 0.001; do
    for answer in on_arrival ahead; do
        target/release/dq-lab experiment --dt "$dt" --answer "$answer" \
            --json "$out/inproc-$answer-$dt.json" > "$out/inproc-$answer-$dt.txt"
    done
done
python3 "$here/answer_modes.py" "$out"

#!/usr/bin/env bash
# End-to-end latency load run (issue 5 point 6). Method and the table it prints:
# docs/performance.md, "End-to-end latency".
#
# For each placement and sample time: (a) the bare UDP echo `dq-lab latency-floor`,
# (b) `fri-emulator` (real time, the push-release scenario, --report) and `dq-admittance run`
# (the shipped config with robot.sample_time_s edited, realtime.require = false, its
# SCHED_FIFO priority, realtime.cpu = the daemon's CPU, logging to a temp dir), each process
# pinned with taskset; then one Markdown table on stdout.
#
# Usage: tools/bench/end_to_end.sh            (from the repository root or anywhere)
#   E2E_SECONDS=60           length of each run, s (try 5 first)
#   E2E_PERIODS="0.001 0.005" sample times, s
#   E2E_PLACEMENTS=one-vcpu   "one-vcpu" (all on cpu 0), "one-vcpu-rt" (the same, but the
#                             daemon's side thread free to use either vCPU; its RT thread is
#                             pinned to cpu 0 by realtime.cpu) and/or "two-vcpu" (emulator and
#                             echo sender on cpu 1, daemon and echo responder on cpu 0)
#   E2E_SCENARIO=push-release a file in config/scenarios/
#   E2E_REPEAT=1              pairs (echo, then emulator + daemon) per placement and sample
#                             time; this VM's floor moves between minutes, so judge ratios
#                             over several pairs
#   E2E_ANSWERS="on_arrival ahead"  realtime.answer values; each runs after the same echo
#   E2E_IDLE_POLL=1           realtime.idle_poll = true for the daemon and --idle-poll for the
#                             echo (a SCHED_IDLE thread spinning on the responder's CPU)
#   E2E_NO_BUILD=1            use the binaries already in $CARGO_TARGET_DIR/release
#   E2E_KEEP=1                keep the work directory (logs, reports, stderr)
# SCHED_FIFO and mlockall need root (or CAP_SYS_NICE and a memlock limit); without them the
# runs still happen and the table says what was not active.
set -euo pipefail

repo=$(cd "$(dirname "$0")/../.." && pwd)
seconds=${E2E_SECONDS:-60}
periods=${E2E_PERIODS:-0.001 0.005}
placements=${E2E_PLACEMENTS:-one-vcpu}
scenario=${E2E_SCENARIO:-push-release}
repeat=${E2E_REPEAT:-1}
answers=${E2E_ANSWERS:-on_arrival ahead}
target=${CARGO_TARGET_DIR:-$repo/target}
bin=$target/release
idle_poll=${E2E_IDLE_POLL:+true}
idle_poll=${idle_poll:-false}
floor_idle_poll=()
[[ $idle_poll == true ]] && floor_idle_poll=(--idle-poll)
# The emulator's default timing.realtime_priority (config/fri-emulator.toml).
emulator_priority=80
# The emulator runs this much longer than the echo: the daemon starts after it (it needs the
# emulator's addresses) and its first second is left out as warm-up (the measurements that
# queue while the daemon sets up are answered late; log.json's response_all_us has them).
startup=2
warm_up=1

if [[ -z ${E2E_NO_BUILD:-} ]]; then
    (cd "$repo" && cargo build --release -p dq-admittance -p dq-lab -p fri-emulator >&2)
fi
for b in dq-admittance dq-lab fri-emulator; do
    [[ -x $bin/$b ]] || { echo "end_to_end: $bin/$b not built" >&2; exit 1; }
done

work=$(mktemp -d "${TMPDIR:-/tmp}/dq-e2e.XXXXXX")
pids=()
cleanup() {
    for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
    if [[ -n ${E2E_KEEP:-} ]]; then echo "end_to_end: work directory kept: $work" >&2
    else rm -rf "$work"; fi
}
trap cleanup EXIT

# The responder (the daemon, and the echo's responder) runs one level group above the sender
# (the emulator, the echo's sender), so that on one vCPU it is woken the moment the
# measurement arrives instead of after the sender's own work, as on a real cell where the KRC
# is another machine. The shipped config's priority (80) is raised for the run.
daemon_priority=$((emulator_priority + 10))

# "p50 / p99 / p99.9 / max" of a latency summary.
quantiles() { jq -r "$1 | \"\(.p50) / \(.p99) / \(.p99_9) / \(.max * 10 | round / 10)\"" "$2"; }
yes_no() { if [[ $1 == true ]]; then echo yes; else echo no; fi; }

rows=()
details=()
for placement in $placements; do
    case $placement in
        one-vcpu) daemon_cpu=0 emulator_cpu=0 daemon_mask=0 ;;
        # Both RT paths on cpu 0 (the daemon's RT thread pinned by realtime.cpu, the emulator
        # whole), the daemon's side thread (log writer, zstd, control socket) free to run on
        # either vCPU, as the service runs.
        one-vcpu-rt) daemon_cpu=0 emulator_cpu=0 daemon_mask=0,1 ;;
        two-vcpu) daemon_cpu=0 emulator_cpu=1 daemon_mask=0 ;;
        *) echo "end_to_end: unknown placement $placement" >&2; exit 2 ;;
    esac
    for period in $periods; do
        for rep in $(seq "$repeat"); do
            run=$work/$placement-$period-$rep
            pair=""
            [[ $repeat -gt 1 ]] && pair=", pair $rep"
            mkdir -p "$run/log"
            ms=$(awk -v p="$period" 'BEGIN{print p * 1000}')
            echo "end_to_end: $placement, $ms ms, pair $rep of $repeat: echo floor, $seconds s" >&2

            # (a) The floor: sender where the emulator runs, responder where the daemon runs.
            "$bin/dq-lab" latency-floor --sample-time "$period" --seconds "$seconds" \
                --cpu "$daemon_cpu" --sender-cpu "$emulator_cpu" \
                --priority "$daemon_priority" --sender-priority "$emulator_priority" \
                "${floor_idle_poll[@]}" --json "$run/floor.json" >&2

            for answer in $answers; do
                run=$work/$placement-$period-$rep-$answer
                mkdir -p "$run/log"
                cp "$work/$placement-$period-$rep/floor.json" "$run/floor.json"
                # (b) Emulator and daemon.
                echo "end_to_end: $placement, $ms ms: emulator + daemon answering $answer, $seconds s" >&2
                awk -v p="$period" -v cpu="$daemon_cpu" -v prio="$daemon_priority" -v poll="$idle_poll" -v answer="$answer" '
                    /^\[/ { section = $0 }
                    section == "[robot]" && /^sample_time_s *=/ { $0 = "sample_time_s = " p }
                    section == "[realtime]" && /^require *=/ { $0 = "require = false" }
                    section == "[realtime]" && /^cpu *=/ { $0 = "cpu = " cpu }
                    section == "[realtime]" && /^priority *=/ { $0 = "priority = " prio }
                    section == "[realtime]" && /^idle_poll *=/ { $0 = "idle_poll = " poll }
                    section == "[realtime]" && /^answer *=/ { $0 = "answer = \"" answer "\"" }
                    { print }' "$repo/config/dq-admittance.toml" > "$run/daemon.toml"
                "$bin/dq-admittance" check-config "$run/daemon.toml" > /dev/null

                # No port is picked and released for another process to bind: the emulator
                # binds port 0 everywhere, prints its addresses and waits (`--remote wait`); the
                # daemon binds its FRI port 0 against them and `status` reports which port it got;
                # that goes to the emulator's stdin.
                # Time the hypervisor ran something else on the daemon's vCPU ("steal", clock ticks in
                # /proc/stat), read around the run: a run the host slowed says so.
                steal_before=$(awk -v c="cpu$daemon_cpu" '$1 == c { print $9 }' /proc/stat)
                mkfifo "$run/emulator.in"
                taskset -c "$emulator_cpu" "$bin/fri-emulator" \
                    --scenario "$repo/config/scenarios/$scenario.toml" --remote wait \
                    --fri-bind 127.0.0.1:0 --netft-bind 127.0.0.1:0 --http-bind 127.0.0.1:0 \
                    --netft-tcp-bind 127.0.0.1:0 \
                    --sample-time "$period" --duration "$((seconds + startup))" --quiet \
                    --report "$run/emulator.json" < "$run/emulator.in" > "$run/emulator.out" 2> "$run/emulator.err" &
                emulator=$!
                pids+=("$emulator")
                exec 3> "$run/emulator.in"
                for _ in $(seq 100); do
                    grep -q '^ready ' "$run/emulator.out" 2>/dev/null && break
                    sleep 0.1
            done
            read -r _ fri netft http _ < "$run/emulator.out" \
                || { echo "end_to_end: the emulator did not start:" >&2; cat "$run/emulator.err" >&2; exit 1; }
            taskset -c "$daemon_mask" "$bin/dq-admittance" run --config "$run/daemon.toml" \
                --fri-bind 127.0.0.1:0 --robot-address "${fri#fri=}" \
                --netft "${netft#netft=}" --netft-http "${http#http=}" \
                --log-dir "$run/log" --control-socket "$run/control.sock" 2> "$run/daemon.err" &
            daemon=$!
            pids+=("$daemon")
            fri_bind=""
            for _ in $(seq 100); do
                fri_bind=$("$bin/dq-admittance" status --json --socket "$run/control.sock" 2>/dev/null \
                    | jq -r '.status.fri_bind // empty') && [[ -n $fri_bind ]] && break
                kill -0 "$daemon" 2>/dev/null || break
                sleep 0.1
            done
            [[ -n $fri_bind ]] \
                || { echo "end_to_end: the daemon did not come up:" >&2; cat "$run/daemon.err" >&2; exit 1; }
            echo "remote $fri_bind" >&3
            exec 3>&-
            wait "$emulator" || { echo "end_to_end: the emulator failed:" >&2; cat "$run/emulator.err" >&2; exit 1; }
            steal_after=$(awk -v c="cpu$daemon_cpu" '$1 == c { print $9 }' /proc/stat)
            # CPU time per daemon thread (utime + stime, clock ticks) before it stops: the side
            # thread's share is the log writer's cost.
            for t in /proc/"$daemon"/task/*; do
                sed -E 's/^[0-9]+ \(([^)]*)\) (.*)$/\1 \2/' "$t/stat" | awk '{print $1, $13 + $14}'
            done > "$run/threads.txt" 2>/dev/null || true
            kill -TERM "$daemon"
            wait "$daemon" || { echo "end_to_end: the daemon failed:" >&2; cat "$run/daemon.err" >&2; exit 1; }

            "$bin/dq-lab" log-timing --skip-s "$warm_up" "$run"/log/*.mcap > "$run/log.json"
            daemon_fifo=yes daemon_mlock=yes
            grep -q 'not available: SCHED_FIFO' "$run/daemon.err" && daemon_fifo=no
            grep -q 'not available: mlockall' "$run/daemon.err" && daemon_mlock=no
            daemon_poll=$idle_poll
            grep -q 'not available: idle poller' "$run/daemon.err" && daemon_poll=false
            emulator_fifo=$(yes_no "$(jq -r .run.realtime_priority "$run/emulator.json")")
            floor_fifo=$(yes_no "$(jq -r .realtime.sched_fifo "$run/floor.json")")
            floor_mlock=$(yes_no "$(jq -r .realtime.mlockall "$run/floor.json")")
            floor_poll=$(yes_no "$(jq -r .realtime.idle_poll "$run/floor.json")")

            response_p99=$(jq -r .response_us.p99 "$run/log.json")
            floor_p99=$(jq -r .response_us.p99 "$run/floor.json")
            ratio=$(awk -v a="$response_p99" -v b="$floor_p99" 'BEGIN{ if (b > 0) printf "%.2f", a / b; else print "-" }')
            rows+=("| $placement (emulator cpu $emulator_cpu, daemon RT thread cpu $daemon_cpu, daemon process cpus $daemon_mask)$pair | $ms ms | $answer \
| $(quantiles .response_us "$run/floor.json") | $(quantiles .round_trip_us "$run/floor.json") \
| $(quantiles .response_us "$run/log.json") | $(quantiles .round_trip_us "$run/emulator.json") \
| $ratio \
| $(jq -r .deadline_misses_after_warm_up "$run/log.json") / $(jq -r '.fri.misses' "$run/emulator.json") / $(jq -r .lost "$run/floor.json") \
| daemon $daemon_fifo/$daemon_mlock/$(yes_no "$daemon_poll"), emulator $emulator_fifo/no/no, echo $floor_fifo/$floor_mlock/$floor_poll \
| $(jq -r '.bytes_per_cycle | round' "$run/log.json") |")
            details+=("$placement, $ms ms$pair, $answer: echo $(jq -r .sent "$run/floor.json") sent \
($(jq -r .overruns "$run/floor.json") re-phased); daemon $(jq -r .cycles "$run/log.json") cycles logged, \
the first $(jq -r .warm_up_cycles "$run/log.json") (${warm_up} s) left out as warm-up \
($(jq -r .deadline_misses "$run/log.json") deadline misses with them, $(jq -r .log_drops "$run/log.json") log drops; response with them \
$(quantiles .response_all_us "$run/log.json"); controller step $(quantiles .compute_us "$run/log.json")); emulator $(jq -r .fri.measurements "$run/emulator.json") \
measurements, $(jq -r .round_trip_us.count "$run/emulator.json") round trips, \
$(jq -r .fri.late_answers "$run/emulator.json") late answers, $(jq -r .run.overruns "$run/emulator.json") re-phased cycles; \
steal on cpu $daemon_cpu $(awk -v a="$steal_before" -v b="$steal_after" -v hz="$(getconf CLK_TCK)" 'BEGIN{printf "%.2f", (b - a) / hz}') s; daemon CPU per thread over the run (s): $(awk -v hz="$(getconf CLK_TCK)" '{printf "%s %.2f, ", $1, $2 / hz}' "$run/threads.txt")of $((seconds + startup)) s")
            done
        done
    done
done

echo
echo "End-to-end latency, $seconds s per run, scenario $scenario, $(date -u +%Y-%m-%dT%H:%MZ), load average $(cut -d' ' -f1-3 /proc/loadavg). Latencies in µs: p50 / p99 / p99.9 / max."
echo
echo "| placement | period | answer | echo response | echo round trip | daemon response | round trip (emulator) | response p99 / echo p99 | misses: daemon / KRC / echo | SCHED_FIFO/mlockall/idle poll | log bytes per cycle |"
echo "|---|---|---|---|---|---|---|---|---|---|---|"
printf '%s\n' "${rows[@]}"
echo
printf -- '- %s\n' "${details[@]}"

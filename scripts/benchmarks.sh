#!/usr/bin/env bash
# Regenerates docs/benchmarks.md from nothing: builds the release binary, runs the benchmark
# commands and writes each one's table verbatim under the command, the commit and the machine
# that produced it. The file is rewritten whole, never appended to.
#
#   scripts/benchmarks.sh [OUT]        # OUT defaults to docs/benchmarks.md
#
# FLEET_BENCH_SEEDS (default 3) sets the seeds of every end-to-end sweep; the planner
# benchmarks use their own defaults. With the default it takes about 35 minutes on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/.."

out=${1:-docs/benchmarks.md}
seeds=${FLEET_BENCH_SEEDS:-3}
case $seeds in
  '' | *[!0-9]* | 0) echo "FLEET_BENCH_SEEDS must be a whole number >= 1, got '$seeds'" >&2; exit 2 ;;
esac

cargo build --release --bin fleet
fleet=${CARGO_TARGET_DIR:-target}/release/fleet
runs=$(mktemp -d)
body=$(mktemp)
trap 'rm -rf "$runs" "$body"' EXIT

commit=$(git rev-parse --short=12 HEAD)
if [ -n "$(git status --porcelain --untracked-files=no)" ]; then
  commit="$commit with uncommitted changes"
fi
cpu=$(sed -n 's/^model name[[:space:]]*: //p' /proc/cpuinfo | head -1)
machine="$(nproc) x ${cpu:-unknown CPU}, $(uname -sr)"

# section TITLE TEXT COMMAND...: a heading, a sentence, the command's stdout in a code block,
# and the stamp. A command that fails (a sweep with a collision exits 3) is still recorded,
# with its exit status.
section() {
  local title=$1 text=$2
  shift 2
  echo "== $*" >&2
  local load status=0 output shown
  # As a user would type it: `fleet`, without the scratch `--out` directory.
  shown=$(printf '%s ' "$@" | sed -e "s#^$fleet #fleet #" -e 's# --out [^ ]*##' -e 's# $##')
  [ -x "$1" ] || { echo "no executable $1" >&2; exit 2; }
  load=$(cut -d' ' -f1 /proc/loadavg)
  output=$("$@" 2>/dev/null) || status=$?
  {
    printf '## %s\n\n%s\n\n```text\n%s\n```\n\n' "$title" "$text" "$output"
    printf 'Command: `%s`' "$shown"
    [ "$status" -eq 0 ] || printf ' (exit status %s)' "$status"
    printf '. Commit %s; %s; load average %s at the start.\n\n' "$commit" "$machine" "$load"
  } >>"$body"
}

section "Planner: time to a first path" \
  "The CL-RRT alone (\`fleet bench planner\`): one process, one core, no bus, every obstacle known, planning from the first planning agent's start to its goal. Each seed is planned three times and the fastest kept. \`<=10 ms\`: the share of seeds whose first path came within 10 ms of planning; \`x naive\`: checked steps per second over a naive closed loop of the same car and controllers timed in the same run (four Euler substeps per 0.04 s step, trig on each, 120 discs, no tree). The default scenarios are \`clutter\`, \`slalom\`, \`moving_obstacles\` and the \`narrow\` family (doors of 1.5, 1.25 and 1.1 car widths, a U-turn bay, a parking slot). Targets: on \`slalom\` a median first path of at most 7 ms and a p90 at most twice it; every \`narrow\` built-in 20 of 20 seeds within 100 ms; 95 % within 10 ms on \`clutter\`, \`slalom\` and \`narrow\`; checked steps per second at least 2.5 times the naive loop's." \
  "$fleet" bench planner

section "Planner: grown trees" \
  "The same planner growing whole cycles of its extension budget (\`--grow\`), the car standing at its start, as trees grow over a run: tree size, the share of samples that gave no leg, and the cost per cycle." \
  "$fleet" bench planner clutter formation_open --grow 60 --seeds 3

section "Bus" \
  "The processes and topics (\`fleet bench bus\`): latency of states (world to agent) and trajectories (agent to every other agent), lockstep ticks per second, and memory." \
  "$fleet" bench bus

section "Real time: state to command" \
  "Real-time runs of generated scenarios with the simulated world (\`fleet bench realtime\`), the world, the monitor and every agent sharing this machine's cores: how soon the world got each state's command, the states no command answered, commands after the next state, planning cycles that missed their tick, extensions per cycle, tracking error and cars home when the run ended. Targets: state-to-command p99 under 2 ms at 8 agents and under 5 ms at 16, no state without a command, no missed planning tick." \
  "$fleet" bench realtime --out "$runs/realtime"

section "Across hosts: the bridge" \
  "States at 25 Hz to N peer processes and their full-size trajectories back (\`fleet bench bridge\`), once on one bus and once with the peers in another fleet domain behind two \`fleet bridge\` processes over Zenoh on loopback: one-way latency, what the bridge adds to the p99, rates and drops. Target: under 1 ms added to a state's p99 at 16 agents." \
  "$fleet" bench bridge

section "Across hosts: communication delay" \
  "Real-time runs split across two fleet domains joined by the bridge (\`fleet bench delay\`), the trajectories crossing between them held back by each one-way delay: collisions, the closest two cars came (footprint gap) against the safety distance, emergency stops and cars home. Target: no collision and no closer than the safety distance at 200 ms." \
  "$fleet" bench delay --out "$runs/delay"

for name in clutter slalom moving_obstacles unknown_map; do
  section "Single-car planning: \`$name\`" \
    "Whole runs through the real processes in lockstep, seeds 1 to $seeds." \
    "$fleet" sweep "$name" --seeds "$seeds" --out "$runs/$name"
done

for name in four_agents four_agents_swap corridor intersection; do
  section "Many agents: \`$name\`" \
    "Whole runs through the real processes in lockstep, seeds 1 to $seeds." \
    "$fleet" sweep "$name" --seeds "$seeds" --out "$runs/$name"
done

section "Many agents: generated, 8 cars" \
  "One generated scenario per seed (\`fleet generate --agents 8\`, 10 disc obstacles), seeds 1 to $seeds." \
  "$fleet" sweep --agents 8 --seeds "$seeds" --out "$runs/generated8"

for name in formation_open formation_obstacles; do
  section "Formation: \`$name\`" \
    "Whole runs through the real processes in lockstep, seeds 1 to $seeds; the last line sums up each follower's distance from its slot." \
    "$fleet" sweep "$name" --seeds "$seeds" --out "$runs/$name"
done

{
  printf '# Benchmarks\n\n'
  printf 'Today'\''s figures, for anyone who wants to know how fast fleet plans and how its\n'
  printf 'scenarios come out. `scripts/benchmarks.sh` wrote this whole file; run it again to\n'
  printf 'refresh it rather than editing it (see [CONTRIBUTING.md](../CONTRIBUTING.md#measuring-and-profiling)).\n'
  printf 'Every table is the command'\''s own output. Wall-clock figures move with the load of the\n'
  printf 'machine (its load average is given); lockstep outcomes (success, collisions, stops,\n'
  printf 'makespans) do not depend on the machine.\n\n'
  cat "$body"
} >"$out"
echo "wrote $out" >&2

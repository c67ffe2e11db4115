#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Crash safety (issue 13): a replay mission and a lockstep simulator mission are SIGKILLed after
# their third submap and resumed with `glossyd --resume DIR`, from another working directory;
# each must end with the outputs of the uninterrupted mission REFERENCE. A mission whose world
# changed before the resume must not meet its checkpoint, leaving DIR as it was, twice. Then the
# refusals: a changed config.json, a corrupt checkpoint, a foreign file, a missing one, a paced
# simulator mission, and options that cannot go with --resume.
# Usage: resume_test.sh GLOSSYD LOG REFERENCE_DIR OUT_DIR
set -uo pipefail
glossyd=$1 log=$2 reference=$3 out=$4
rm -rf "$out"
mkdir -p "$out"
fail() { echo "resume_test: FAIL $*"; exit 1; }

# Runs glossyd with "$@", SIGKILLs it once its stderr shows submap 3, and checks it died early.
kill_after_third() {
  local dir=$1
  shift
  "$glossyd" "$@" --set web.enabled=false --out "$dir" >"$dir.out" 2>"$dir.err" &
  local pid=$!
  for _ in $(seq 3000); do
    grep -q "submap 3/" "$dir.err" 2>/dev/null && break
    kill -0 "$pid" 2>/dev/null || break
    sleep 0.01
  done
  kill -KILL "$pid" 2>/dev/null
  wait "$pid"
  local status=$?
  [ "$status" = 137 ] || fail "$dir: glossyd was not killed (exit $status)"
  [ -e "$dir/metrics.json" ] && fail "$dir: the mission ended before the kill"
  [ -e "$dir/checkpoint.bin" ] || fail "$dir: no checkpoint after 3 submaps"
}

resume_and_compare() {
  local dir=$1
  (cd / && "$glossyd" --resume "$dir" --quiet) >"$dir.resume.out" 2>"$dir.resume.err" ||
    fail "$dir: --resume exited $? ($(tail -3 "$dir.resume.err"))"
  grep -q "match the checkpoint" "$dir.resume.err" || fail "$dir: the checkpoint was not met"
  for f in events.jsonl graph.g2o metrics.json map.bt map.ply map_truth.ply \
    trajectory_estimated.tum trajectory_deadreckoning.tum trajectory_truth.tum; do
    cmp -s "$dir/$f" "$reference/$f" || fail "$dir/$f differs from $reference/$f"
  done
  echo "resume_test: $dir resumed: $(grep -o 'submaps 1-[0-9]* flown again match' "$dir.resume.err"), outputs identical"
}

# A replay and a simulator mission, both paced at 5x by the mission thread itself
# (--single-thread: the same mission as lockstep, only slower, so that the kill surely comes
# before the end even on a loaded machine), killed and resumed.
kill_after_third "$out/replay" --hal replay "$log" --seed 7 --submaps 6 --single-thread --time-scale 5
resume_and_compare "$out/replay"
kill_after_third "$out/sim" --seed 7 --submaps 6 --single-thread --time-scale 5
resume_and_compare "$out/sim"

# The world changes between the kill and the resume (its box moves): the mission flown again
# does not meet the checkpoint, exits 1 and leaves DIR as it was, so a second try fails alike.
world=$(dirname "$0")/../../config/worlds/tank.json
sed 's/"center": \[1.9, 0.8, 2.0\]/"center": [1.5, 0.8, 2.0]/' "$world" >"$out/world.json"
grep -q '"center": \[1.5, 0.8, 2.0\]' "$out/world.json" || fail "the test world was not changed"
cp "$world" "$out/world_kept.json"
cp "$(dirname "$world")"/*.obj "$out/"  # the world's meshes, beside it
cp "$out/world_kept.json" "$out/world_now.json"
kill_after_third "$out/changed_world" --seed 7 --submaps 6 --world "$out/world_now.json" \
  --single-thread --time-scale 5
cp "$out/world.json" "$out/world_now.json"
checkpoint_before=$(cksum <"$out/changed_world/checkpoint.bin")
for attempt in 1 2; do
  "$glossyd" --resume "$out/changed_world" --quiet >"$out/changed_world.resume$attempt.out" 2>&1
  status=$?
  [ "$status" = 1 ] || fail "a resume with a changed world exited $status (attempt $attempt)"
  grep -q "differs from .*checkpoint.bin at submap 3\|before the checkpoint's submap" \
    "$out/changed_world.resume$attempt.out" ||
    fail "the changed world was not found out: $(tail -3 "$out/changed_world.resume$attempt.out")"
  [ "$(cksum <"$out/changed_world/checkpoint.bin")" = "$checkpoint_before" ] ||
    fail "a failed resume changed the checkpoint"
  [ -e "$out/changed_world/metrics.json" ] && fail "a failed resume wrote outputs"
done
echo "resume_test: a changed world is found out at the checkpoint, twice, and DIR is kept"

# Refusals, each naming the file and what is wrong (exit 1), or the usage (exit 2).
expect() {
  local want=$1 pattern=$2
  shift 2
  "$@" >"$out/refusal.out" 2>&1
  local status=$?
  [ "$status" = "$want" ] || fail "$* exited $status, not $want: $(cat "$out/refusal.out")"
  grep -q -- "$pattern" "$out/refusal.out" || fail "$* did not say '$pattern': $(cat "$out/refusal.out")"
}
cp -r "$out/replay" "$out/changed"
sed -i 's/"seed": 7/"seed": 8/' "$out/changed/config.json"
expect 1 "config.json is not the configuration the checkpoint was written with" \
  "$glossyd" --resume "$out/changed"
cp -r "$out/replay" "$out/corrupt"
printf 'X' | dd of="$out/corrupt/checkpoint.bin" bs=1 seek=40 conv=notrunc status=none
expect 1 "corrupt/checkpoint.bin: checkpoint CRC mismatch (corrupt)" "$glossyd" --resume "$out/corrupt"
cp -r "$out/replay" "$out/foreign"
cp "$out/foreign/config.json" "$out/foreign/checkpoint.bin"
expect 1 "foreign/checkpoint.bin: " "$glossyd" --resume "$out/foreign"
expect 1 "nowhere/checkpoint.bin" "$glossyd" --resume "$out/nowhere"
expect 2 "--resume needs the mission's directory" "$glossyd" --resume ""
"$glossyd" --seed 7 --submaps 1 --time-scale 50 --quiet --set web.enabled=false \
  --out "$out/paced" >/dev/null 2>&1 || fail "the paced mission failed"
expect 1 "the simulator was paced" "$glossyd" --resume "$out/paced"
expect 2 "only --quiet, --linger and --single-thread go with it" \
  "$glossyd" --resume "$out/replay" --seed 3
echo "resume_test: every refusal named its cause"

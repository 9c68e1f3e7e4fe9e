#!/bin/bash
# Checkpoints lose nothing: a run stopped by SIGTERM, one killed by SIGKILL after a periodic
# checkpoint, and one whose checkpoint write fails, each resumed with `drydem run --resume`,
# end bitwise equal to an uninterrupted run (tests/check_resume.py compares the outputs).
# Usage: check_resume.sh DRYDEM WORKDIR
set -u
BIN=$1
W=$2
SRC=$(cd "$(dirname "$0")/.." && pwd)
CFG="$SRC/configs/spheres.toml"
# time.safety 0.01 (finer than the default): the sphere runs last about 2 s on 2 cores, long
# enough for the signals and the periodic checkpoints (every 0.3 or 0.5 s) to land.
OPTS=(--run.max_time 4e-6 --time.safety 0.01 --run.threads 2 --run.progress false --output.frame_interval 4e-7)
fail() { echo "check_resume: FAIL: $*"; exit 1; }
umount "$W/full" 2> /dev/null
rm -rf "$W" && mkdir -p "$W" || exit 1

# wait_for FILE: until it exists (at most 60 s)
wait_for() { for _ in $(seq 600); do [ -e "$1" ] && return 0; sleep 0.1; done; return 1; }

# timed CMD...: runs CMD and sets WALL to its wall time in seconds.
timed() {
  local t0
  t0=$(date +%s.%N)
  "$@"
  local rc=$?
  WALL=$(awk -v a="$t0" -v b="$(date +%s.%N)" 'BEGIN { print b - a }')
  return $rc
}

# sigterm_run WHAT DIR REF_WALL ARGS...: starts `drydem run ARGS --out DIR`, sends SIGTERM
# after 0.4 of the uninterrupted run's wall time REF_WALL (counted from its run.log, so well
# inside the stepping however fast the build is), and expects exit code 5 (a checkpoint
# written). A run that ends before the signal lands (exit code 0) is tried once more with a
# quarter of that delay; a second miss fails.
sigterm_run() {
  local what=$1 dir=$2 ref=$3
  shift 3
  local after rc
  after=$(awk -v r="$ref" 'BEGIN { print 0.4 * r }')
  for try in 1 2; do
    rm -rf "$dir"
    "$BIN" run "$@" --out "$dir" > "$dir.log" 2>&1 &
    local pid=$!
    wait_for "$dir/run.log" || fail "$what: the run did not start"
    sleep "$after"
    kill -TERM $pid 2> /dev/null
    wait $pid
    rc=$?
    [ $rc -eq 0 ] && [ $try -eq 1 ] || break
    echo "check_resume: $what: the run ended before SIGTERM landed (after ${after} s); again with a quarter of the delay"
    after=$(awk -v a="$after" 'BEGIN { print a / 4 }')
  done
  [ $rc -eq 5 ] || fail "$what: exit code $rc, expected 5 (interrupted); the kill may have come too late"
}

timed "$BIN" run "$CFG" --out "$W/a" "${OPTS[@]}" > "$W/a.log" 2>&1 || fail "the uninterrupted run failed"

# SIGTERM: the run writes a checkpoint and stops with exit code 5.
sigterm_run SIGTERM "$W/b" "$WALL" "$CFG" "${OPTS[@]}"
[ -f "$W/b/checkpoint.bin" ] || fail "SIGTERM: no checkpoint.bin"
grep -q '"status": "interrupted"' "$W/b/summary.json" || fail "SIGTERM: summary.json does not say interrupted"
ck_bytes=$(stat -c %s "$W/b/checkpoint.bin")
"$BIN" run --resume "$W/b" > "$W/b2.log" 2>&1 || fail "resume after SIGTERM failed: $(tail -3 "$W/b2.log")"
[ ! -e "$W/b/checkpoint.bin" ] || fail "a completed run left its checkpoint"
/usr/bin/python3 "$SRC/tests/check_resume.py" "$W/a" "$W/b" || fail "SIGTERM + resume differs from the uninterrupted run"

# SIGKILL gives no warning: the periodic checkpoint is what is left.
"$BIN" run "$CFG" --out "$W/c" "${OPTS[@]}" --run.checkpoint_interval 0.5 > "$W/c.log" 2>&1 &
pid=$!
wait_for "$W/c/checkpoint.bin" || fail "run c wrote no periodic checkpoint"
sleep 0.3
kill -KILL $pid
wait $pid 2> /dev/null
"$BIN" run --resume "$W/c" > "$W/c2.log" 2>&1 || fail "resume after SIGKILL failed: $(tail -3 "$W/c2.log")"
/usr/bin/python3 "$SRC/tests/check_resume.py" "$W/a" "$W/c" || fail "SIGKILL + resume differs from the uninterrupted run"

# A checkpoint that cannot be written (its temporary name is taken by a folder): the run
# stops with exit code 1 and a message, and the previous checkpoint still resumes.
"$BIN" run "$CFG" --out "$W/d" "${OPTS[@]}" --run.checkpoint_interval 0.3 > "$W/d.log" 2>&1 &
pid=$!
wait_for "$W/d/checkpoint.bin" || fail "run d wrote no periodic checkpoint"
until mkdir "$W/d/checkpoint.bin.tmp" 2> /dev/null; do sleep 0.01; done
wait $pid
rc=$?
[ $rc -eq 1 ] || fail "unwritable checkpoint: exit code $rc, expected 1"
grep -q "previous checkpoint .* is intact" "$W/d.log" || fail "unwritable checkpoint: no clear message: $(tail -2 "$W/d.log")"
rmdir "$W/d/checkpoint.bin.tmp" 2> /dev/null
"$BIN" run --resume "$W/d" > "$W/d2.log" 2>&1 || fail "resume from the intact checkpoint failed: $(tail -3 "$W/d2.log")"
/usr/bin/python3 "$SRC/tests/check_resume.py" "$W/a" "$W/d" || fail "resume from the intact checkpoint differs"

# A full disk: a tmpfs with room for one checkpoint and the first frame with the room drydem
# keeps for a checkpoint (1.5 of its size and 1 MiB, run/output: set_reserve), plus 200 kB for
# run.h5 with that frame, where mounting is allowed. The second checkpoint does not fit:
# the run stops with exit code 1 before it fills the disk (or with "No space left on device"),
# and its checkpoint is whole and resumes bitwise (against an uninterrupted run with the same
# two frames).
GOPTS=(--run.max_time 4e-6 --time.safety 0.01 --run.threads 2 --run.progress false --output.frame_interval 1 --run.checkpoint_interval 0.3)
if mkdir -p "$W/full" && mount -t tmpfs -o size=$(( (ck_bytes * 3 / 2 + 1048576 + 200000) / 1024 ))k tmpfs "$W/full" 2> /dev/null; then
  umount "$W/full"
  "$BIN" run "$CFG" --out "$W/ga" "${GOPTS[@]}" > "$W/ga.log" 2>&1 || fail "full disk: the reference run failed"
  mount -t tmpfs -o size=$(( (ck_bytes * 3 / 2 + 1048576 + 200000) / 1024 ))k tmpfs "$W/full" || fail "full disk: mount failed"
  "$BIN" run "$CFG" --out "$W/full/g" "${GOPTS[@]}" > "$W/g.log" 2>&1
  rc=$?
  cp -r "$W/full/g" "$W/g"
  umount "$W/full"
  [ $rc -eq 1 ] || fail "full disk: exit code $rc, expected 1"
  # drydem stops before the disk is full (room for a frame and a checkpoint kept), with the
  # state in a checkpoint; a write that fails all the same keeps the previous one.
  grep -Eq "nearly full: .* stopped before writing it|No space left on device; the previous checkpoint .* is intact" "$W/g.log" ||
    fail "full disk: no clear message: $(tail -2 "$W/g.log")"
  "$BIN" run --resume "$W/g" > "$W/g2.log" 2>&1 || fail "full disk: resume failed: $(tail -3 "$W/g2.log")"
  /usr/bin/python3 "$SRC/tests/check_resume.py" "$W/ga" "$W/g" || fail "full disk: resume differs"
else
  echo "check_resume: no tmpfs mount here; the full-disk case is skipped"
fi

# Platelets: bodies, quaternions and their members resume bitwise too.
cat > "$W/filament.toml" << 'TOML'
[scene]
kind = "filament"
[filament]
lz = 8e-6
phi_platelets = 0.15
phi_spheres = 0.2
[box]
lx = 8e-6
ly = 8e-6
[bridge]
enabled = true
[drying]
enabled = true
front_speed = 2.0
[run]
max_time = 4e-6
threads = 2
progress = false
[time]
safety = 0.02
[output]
frame_interval = 8e-7
TOML
timed "$BIN" run "$W/filament.toml" --out "$W/e" > "$W/e.log" 2>&1 || fail "the platelet run failed"
sigterm_run "platelets, SIGTERM" "$W/f" "$WALL" "$W/filament.toml"
"$BIN" run --resume "$W/f" > "$W/f2.log" 2>&1 || fail "platelets: resume failed: $(tail -3 "$W/f2.log")"
/usr/bin/python3 "$SRC/tests/check_resume.py" "$W/e" "$W/f" || fail "platelets: SIGTERM + resume differs"

# Binder bonds (their per-slot state and the broken count) resume bitwise too (at E = 1e8, where
# the dried region does not collapse, until bonds have formed and broken).
BOPTS=(--binder.enabled true --material.youngs_modulus 1e8 --run.max_time 2.5e-6)
timed "$BIN" run "$W/filament.toml" --out "$W/h" "${BOPTS[@]}" > "$W/h.log" 2>&1 || fail "the binder run failed"
grep -q '"bonds_broken": [1-9]' "$W/h/summary.json" || fail "binder: summary.json counts no broken bond"
sigterm_run "binder, SIGTERM" "$W/i" "$WALL" "$W/filament.toml" "${BOPTS[@]}"
"$BIN" run --resume "$W/i" > "$W/i2.log" 2>&1 || fail "binder: resume failed: $(tail -3 "$W/i2.log")"
/usr/bin/python3 "$SRC/tests/check_resume.py" "$W/h" "$W/i" || fail "binder: SIGTERM + resume differs"

# Resuming what is not there, or with a changed configuration, is refused (exit 2).
"$BIN" run --resume "$W/nothing" > /dev/null 2>&1
[ $? -eq 2 ] || fail "--resume of a missing folder: expected exit code 2"
"$BIN" run --resume "$W/a" --material.friction 0.5 > /dev/null 2>&1
[ $? -eq 2 ] || fail "--resume with a changed key: expected exit code 2"
echo "check_resume: SIGTERM, SIGKILL, a failed checkpoint write, a full disk (where tmpfs mounts), a platelet run and a binder run all resume bitwise"

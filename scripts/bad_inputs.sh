#!/usr/bin/env bash
# Usage: bash scripts/bad_inputs.sh TREE: runs the bad inputs of issue 13 with the mjcbf
# source tree TREE (PYTHONPATH=TREE), each in a scratch directory, and prints one table
# row per input (exit status, first output lines) and what survived.
TREE=$1
export PYTHONPATH=$TREE MUJOCO_GL=egl
S=$TREE/scenes
M="python -m mjcbf"
W=$(mktemp -d); cd $W
row() { # label, command...
  local label=$1; shift
  out=$( { "$@"; } 2>&1 ); rc=$?
  first=$(printf '%s' "$out" | grep -v '^\s*$' | grep -v "UserWarning\|child = cls" | head -2 | tr '\n' ' ' | cut -c1-230)
  printf '| %s | %s | `%s` |\n' "$label" "$rc" "$first"
}
mkdir -p user && echo thesis > user/thesis.tex
row "--out DIR (existing, user file)" $M run $S/circle4.toml --out user --quiet
echo "after: user/thesis.tex exists: $( [ -f user/thesis.tex ] && echo yes || echo NO)"
mkdir -p dot && echo keep > dot/sentinel.txt && cd dot
row "--out ." $M run $S/circle2.toml --out . --quiet
echo "after: sentinel exists: $( [ -f sentinel.txt ] && echo yes || echo NO)"; cd $W
$M run $S/circle2.toml --out r2 --quiet; echo mine > r2/notes.txt
row "rerun into a run dir with a user file" $M run $S/circle2.toml --out r2 --quiet
echo "after: r2/notes.txt exists: $( [ -f r2/notes.txt ] && echo yes || echo NO)"
mkdir -p a/b && cd a/b
row "--set name=../../evil" $M run $S/circle2.toml --set name=../../evil --quiet
echo "after: dirs: $(ls -d $W/evil* $W/a/evil* $W/a/b/runs/* 2>/dev/null | sed "s#$W/##" | tr '\n' ' ')"; cd $W
row "--agents 6 on circle4.toml" $M run $S/circle4.toml --agents 6
row "hVO infeasible" $M run circle --agents 8 --method hvo --seed 1 --out h1
row "wheeled car diverges" $M run $S/circle8.toml --set dynamics=ackermann --out d1
row "ORCA on doorway" $M run $S/doorway.toml --method orca --out o1
row "sampling method QP line" sh -c "$M run $S/circle4.toml --method vo --out v1 | grep -i 'QP\|collision\|contact'"
row "hard-row grammar (circle8)" sh -c "$M run $S/circle8.toml --out c8 | grep -i 'hard-row'"
row "mjcbf --version" $M --version
row "mjcbf (no command)" $M
row "run --help lists methods" sh -c "$M run --help | grep -i -c 'orca'"
row "--size without --video" $M run $S/circle2.toml --size 320x240 --out s1
mkdir -p ro && chmod 500 ro
row "sweep --table unwritable" $M sweep --methods cbfvo --agents 2 --seeds 1 --out sw --table /proc/x/t.md --quiet
row "sweep --out is a file" sh -c "touch f; $M sweep --methods cbfvo --agents 2 --seeds 1 --out f --quiet"
row "guarantee_line.py --help" timeout 60 python $TREE/scripts/guarantee_line.py --help
rm -rf $W

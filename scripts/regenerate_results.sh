#!/usr/bin/env bash
# Regenerate every file in results/, in order, with the commands results/README.md lists.
#
#   bash scripts/regenerate_results.sh            # everything (about 4-5 hours on 2 cores: the steps below sum to ~260 min, hardrvo more)
#   bash scripts/regenerate_results.sh table soak # only these steps
#
# Steps: table fig3 cars scenes soak guarantee readings deadlock hard ymove trigger room joint shake hardrvo filter chatter sphere
# table3d formations3d quad exact solvers robustness stretch bench overhead bench10k episode compile scale render frame media digests.
# "scale" and "render" only measure: results/scale_runs.md and
# results/render_timing.md are written by hand from what they print (their
# logs go to $LOGS). At the end, scripts/doc_figures.py --check lists every
# number in README.md and docs/ that no longer matches its results file
# (python scripts/doc_figures.py --write rewrites them).
#
# Needs the package installed with its extras for the baselines
# (pip install -e ".[test,peers]"), MUJOCO_GL=egl (set here), and a clone
# (run from anywhere; it changes to the repository root).
set -euo pipefail
cd "$(dirname "$0")/.."
export MUJOCO_GL="${MUJOCO_GL:-egl}"
# The portable numerics (mjcbf/numerics.py): PIQP's, OpenBLAS's and numpy's
# AVX2 code paths, so that every figure but a timing comes out the same to
# the bit on any x86-64 CPU with AVX2 (checked on two CPUs: one figure in each
# of two 3-D tables still differs, results/README.md; MJCBF_NUMERICS=native
# opts out).
export MJCBF_NUMERICS="${MJCBF_NUMERICS:-portable}"
if [ "$MJCBF_NUMERICS" = portable ]; then
    export OPENBLAS_CORETYPE=Haswell
    # (numpy's AVX-512 loops off where the CPU has them: numpy warns of others)
    if grep -qw avx512f /proc/cpuinfo 2>/dev/null; then
        export NPY_DISABLE_CPU_FEATURES="X86_V4 AVX512_ICL AVX512_SPR"
    fi
fi
LOGS="${LOGS:-runs/regenerate-logs}"
mkdir -p "$LOGS"
STEPS=("$@")
[ ${#STEPS[@]} -eq 0 ] && STEPS=(table fig3 cars scenes soak guarantee readings deadlock hard ymove trigger room joint shake hardrvo filter
                               chatter sphere table3d formations3d quad exact solvers robustness stretch bench overhead bench10k episode compile scale render frame media digests)

headed() {  # CMD | headed OUT TITLE "CMD"; placed OUT: OUT is a title, the command line, then stdin
    # (written beside OUT first: a failing CMD stops the script before "placed"
    # moves it in, so OUT is written whole or not at all)
    { echo "# $2"; echo; echo "Command: \`$3\` (commit $(git rev-parse --short HEAD))"; echo
      cat; } > "$(dirname "$1")/.$(basename "$1").part"
}

placed() {  # placed OUT: move the file "headed" wrote into place
    mv -f "$(dirname "$1")/.$(basename "$1").part" "$1"
}

step() {  # step NAME: announce it, with the time
    echo "=== $(date -u +%H:%M:%S) $1" >&2
}

for s in "${STEPS[@]}"; do
    case "$s" in
    frame)  # docs/circle12_frame.png, the README's frame at t = 8 s (~20 s)
        step "$s"
        python scripts/readme_frame.py --overwrite ;;
    media)  # docs/media/*.mp4 (the README's videos) and results/media.md (~4 min)
        step "$s"
        python scripts/media.py --overwrite ;;
    table)  # results/table.md, table.csv, table_ours.md (~5 min from scratch)
        step "$s"
        python scripts/reproduce_table.py --overwrite --force --quiet ;;
    fig3)   # results/fig3.png, from the runs the table step cached in runs/sweep/
        step "$s"
        dirs=""
        for n in 02 04 08 12; do for m in cbfvo vo rvo hvo ovvo cbf orca; do
            dirs="$dirs runs/sweep/code/$m/n$n-s000"; done; done
        # shellcheck disable=SC2086
        mjcbf plot $dirs --cols 7 --out results/fig3.png --overwrite ;;
    cars)   # results/table_cars.md, table_cars_stopping.md, table_cars_sampled.md (~2 min)
        step "$s"
        python scripts/reproduce_cars.py --overwrite --seeds 10 --workers 2
        python scripts/reproduce_cars.py --overwrite --seeds 10 --workers 2 --barrier stopping \
            --out results/table_cars_stopping.md
        python scripts/reproduce_cars.py --overwrite --seeds 10 --workers 2 --barrier sampled \
            --out results/table_cars_sampled.md ;;
    scenes) # results/scenes.md, results/scenes_pinned.md (~8 min)
        step "$s"
        python scripts/scenes_table.py --overwrite --seeds 10 --jobs 2 --out results/scenes.md
        python scripts/scenes_table.py --overwrite --seeds 10 --jobs 2 \
            --scenes doorway,pillars,crossing4,doorway_narrow --methods cbfvo,cbfvo+deadlock \
            --set params.pin_range=2.0 --out results/scenes_pinned.md ;;
    soak)   # results/soak.md (~1 min)
        step "$s"
        python scripts/soak.py --overwrite ;;
    guarantee)  # results/guarantee_line.md
        step "$s"
        python scripts/guarantee_line.py --overwrite ;;
    readings)   # results/baseline_readings.md (~20 min)
        step "$s"
        python scripts/baseline_readings.py --overwrite ;;
    deadlock)   # results/deadlock.md (~20 min)
        step "$s"
        python scripts/deadlock_compare.py --overwrite ;;
    hard)       # results/hard.md, hard.json, hard_noyield.md, random20_seeds40.md (~45 min)
        step "$s"
        python scripts/hard_suite.py --overwrite --seeds 10 --methods cbfvo,cbfvo+deadlock,orca --workers 2 \
            --out results/hard.md
        python scripts/hard_suite.py --overwrite --seeds 10 --methods cbfvo+deadlock+noyield --workers 2 \
            --out results/hard_noyield.md
        python scripts/hard_suite.py --overwrite --seeds 40 --rows random20 \
            --methods cbfvo+deadlock+noyield,cbfvo+deadlock --workers 2 \
            --out results/random20_seeds40.md ;;
    ymove)      # results/random20_ymove.md (~4 min): [deadlock] yield_moving against the default
        step "$s"
        python scripts/hard_suite.py --overwrite --seeds 40 --rows random20 \
            --methods cbfvo+deadlock,cbfvo+deadlock+ymove --workers 2 \
            --out results/random20_ymove.md ;;
    trigger)    # results/random20_trigger.md (~4 min): [deadlock] trigger = "progress" against the default
        step "$s"
        python scripts/hard_suite.py --overwrite --seeds 40 --rows random20 \
            --methods cbfvo+deadlock,cbfvo+deadlock+progress --workers 2 \
            --out results/random20_trigger.md ;;
    room)       # results/random20_room.md, circle16_room.md (~12 min): [deadlock] yield_room
                # (the default) against the previous rule over random20's seeds 0-39, and
                # the previous rule on the packed circle in the paper setting (hard.md has
                # the default there)
        step "$s"
        python scripts/hard_suite.py --overwrite --seeds 40 --rows random20 \
            --methods cbfvo+deadlock,cbfvo+deadlock+noroom --workers 2 \
            --out results/random20_room.md
        python scripts/hard_suite.py --overwrite --seeds 10 --rows circle16_r3-paper \
            --methods cbfvo+deadlock+noroom --workers 2 --out results/circle16_room.md ;;
    joint)      # results/safety_joint.md, scenes_fallback.md, soak_fallback.md (~10 min):
                # the joint conflict resolution (the default) against the fallback alone
        step "$s"
        python scripts/safety_joint.py --overwrite --seeds 10 --workers 2
        python scripts/scenes_table.py --overwrite --seeds 10 --jobs 2 --methods cbfvo,cbfvo+deadlock \
            --set params.joint_conflicts=false --out results/scenes_fallback.md
        python scripts/soak.py --overwrite --set params.joint_conflicts=false --out results/soak_fallback.md ;;
    shake)      # results/shake.md, shake_agent.md, hard_fallback.md (~5 min): rounding-level
                # nudges of the starts, with the cluster's and with each agent's relaxed QP
        step "$s"
        python scripts/shake.py --overwrite
        python scripts/shake.py --overwrite --set 'params.conflict_fallback="agent"' \
            --out results/shake_agent.md
        python scripts/hard_suite.py --overwrite --seeds 10 --rows doorway_narrow \
            --methods cbfvo,cbfvo+peragent,cbfvo+deadlock,cbfvo+deadlock+peragent --workers 2 \
            --out results/hard_fallback.md ;;
    hardrvo)    # results/hard_rvo.md, hard_rvo.json (RVO's sampling: 20-1400 s per run)
        step "$s"
        python scripts/hard_suite.py --overwrite --seeds 1 --methods rvo \
            --rows circle16_r3,random20,cross4_fast,radii8,doorway,doorway_narrow --workers 2 \
            --out results/hard_rvo.md ;;
    filter)     # results/filter_greedy.md (~30 s)
        step "$s"
        python examples/filter_own_policy.py --seeds 10 --method cbfvo cbf hvo | grep "^|" \
            | headed results/filter_greedy.md \
            "A greedy nominal policy on circle12, with and without the CBF-VO family's filters" \
            "python examples/filter_own_policy.py --seeds 10 --method cbfvo cbf hvo"
        placed results/filter_greedy.md ;;
    chatter)    # results/chatter.md (~20 s)
        step "$s"
        python scripts/chatter.py --overwrite ;;
    sphere)     # results/sphere_swaps.md (~30 s)
        step "$s"
        python scripts/sphere_swaps.py --agents 8 16 32 --seeds 10 --timing-seeds 3 | headed \
            results/sphere_swaps.md \
            "Sphere swaps in 3-D and the controller time against the planar circle" \
            "python scripts/sphere_swaps.py --agents 8 16 32 --seeds 10 --timing-seeds 3"
        placed results/sphere_swaps.md ;;
    quad)       # results/quad.md (~75 s)
        step "$s"
        python scripts/quad_results.py --overwrite ;;
    table3d)    # results/table_3d.md (~17 min)
        step "$s"
        python scripts/table_3d.py --overwrite ;;
    formations3d) # results/formations_3d.md (~2 min)
        step "$s"
        python scripts/formations_3d.py --overwrite --seeds 10 --out results/formations_3d.md ;;
    exact)      # results/verify_exact.md, verify_exact_3d.md (~10 min)
        step "$s"
        { echo '```'; python scripts/verify_exact.py --max-qps 100000; echo '```'; } | headed \
            results/verify_exact.md \
            "The exact 2-D QP solver against PIQP on 100 000 recorded controller QPs" \
            "python scripts/verify_exact.py --max-qps 100000"
        placed results/verify_exact.md
        { echo '```'; python scripts/verify_exact.py --dim 3 --max-qps 60000; echo '```'; } \
            | headed results/verify_exact_3d.md \
            "The exact 3-D QP solver against PIQP on 60 000 recorded controller QPs" \
            "python scripts/verify_exact.py --dim 3 --max-qps 60000"
        placed results/verify_exact_3d.md ;;
    digests)    # results/digests.json (~1 min)
        step "$s"
        python scripts/digests.py --overwrite --out results/digests.json ;;
    robustness) # results/robustness.md, .json, .png: the 960 runs of the published file
                # in one sweep (~20 min)
        step "$s"
        python scripts/robustness.py --overwrite --rvo-seeds 10 --rvo-levels 0,1,2,3 \
            --rvo-scenes circle12,random20 ;;
    bench)  # results/bench.md (without the same-process comparisons with older
            # revisions: bench.py's --reference option is gone; see results/README.md)
        step "$s"
        python scripts/bench.py --overwrite ;;
    solvers)   # results/solver_runs.md (~5 min: every scene, PIQP and the exact solver)
        step "$s"
        python scripts/solver_runs.py --overwrite ;;
    stretch)   # results/stretch_check.md (~1 min: every scene, stretches on and off)
        step "$s"
        python scripts/stretch_check.py --overwrite ;;
    overhead)  # results/overhead.md (~20 s: the run loop against a compiled loop)
        step "$s"
        python scripts/overhead.py --overwrite ;;
    bench10k)  # results/bench_10k.md (~5 min, ~4 GB)
        step "$s"
        python scripts/bench.py --overwrite --sizes 10000 --steps 40 --repeats 1 --block-steps 20 \
            --out results/bench_10k.md ;;
    episode)   # results/episode_wall.md (~10 min: crossing1000, PIQP and exact)
        step "$s"
        python scripts/episode_wall.py --overwrite ;;
    compile)   # results/compile_time.md (~3 min: two cold and two warm runs)
        step "$s"
        python scripts/compile_time.py --overwrite ;;
    scale)  # measurements for results/scale_runs.md (~20 min; edit the file by hand)
        step "$s"
        for args in "scenes/circle100.toml --out runs/circle100" \
                    "scenes/circle100.toml --method orca --out runs/circle100_orca" \
                    "scenes/crossing1000.toml --out runs/crossing1000" \
                    "scenes/crossing1000.toml --method orca --out runs/crossing1000_orca" \
                    "scenes/crossing1000.toml --set duration=300 --out runs/crossing1000_300"; do
            # shellcheck disable=SC2086
            /usr/bin/time -v mjcbf run $args 2>&1 | tee -a "$LOGS/scale_runs.log"
        done
        python scripts/arrivals.py runs/crossing1000 --inside 28.75 | tee -a "$LOGS/scale_runs.log" ;;
    render) # measurements for results/render_timing.md (~1 min; edit the file by hand)
        step "$s"
        tmp="$(mktemp -d)"
        /usr/bin/time -v mjcbf run scenes/circle12.toml --video "$tmp/out30.mp4" --overwrite \
            --set stop_at_goal=false --set duration=30 --out "$tmp/r30" 2>&1 \
            | tee -a "$LOGS/render_timing.log"
        mjcbf run scenes/circle12.toml --video "$tmp/out.mp4" --overwrite --out "$tmp/r12v" \
            | tee -a "$LOGS/render_timing.log"
        rm -rf "$tmp" ;;
    *)
        echo "regenerate_results.sh: unknown step '$s' (steps: table fig3 cars scenes soak" \
             "guarantee readings deadlock hard ymove trigger room joint hardrvo filter chatter sphere" \
             "table3d formations3d quad exact" \
             "robustness" \
             "bench bench10k episode compile scale" \
             "render frame" \
             "digests)" >&2
        exit 2 ;;
    esac
done

step "doc figures"
python scripts/doc_figures.py --check || {
    echo "regenerate_results.sh: the docs quote numbers that changed;" \
         "python scripts/doc_figures.py --write updates them" >&2
    exit 1
}

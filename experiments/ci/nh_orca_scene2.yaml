# The bands this project's CI gates on (tests/test_eval.py runs
# `python -m cacda_bench.eval scene2 --trials 2 --methods nh-orca --check experiments/ci/nh_orca_scene2.yaml`).
# NH-ORCA in scene 2: Table 5 reports ANC 0.15 (0.48), time 22.18 (0.66) s; the bands are wide
# enough for two trials and tight enough to catch a broken cascade, sensor or planner.
methods:
  nh-orca:
    success_rate: {min: 1.0}
    anc: {max: 2.0}
    time: {min: 18.0, max: 28.0}

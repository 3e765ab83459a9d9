# Simulated acquisition: with data_source: simulate, every session of the study is made by
# the simulated rig (fingernail.acquisition) — grid type drawn per session from the
# session's seed unless simulation.grid fixes it; seeds derive from study.seed and the
# session id. With data_source: recorded this rule does not exist and data/raw is given.

if SIMULATE:

    rule simulate_session:
        output:
            session=RAW + "/session.json",
            logs=[RAW + f"/logs/traj_{k}.txt" for k in TRAJECTORIES],
            images=directory(RAW + "/images"),
            truth=TRUTH + "/truth.parquet",
            contours=TRUTH + "/contours.npz",
        params:
            seed=config["study"]["seed"],
            simulation=config.get("simulation", {}),
            raw_root=DATA + "/raw",
            truth_root=DATA + "/truth",
        log:
            "logs/simulate_session/" + SID + ".log",
        benchmark:
            "benchmarks/simulate_session/" + SID + ".tsv"
        script:
            "../scripts/simulate_session.py"

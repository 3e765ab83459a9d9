# Simulated acquisition: with data_source: simulate, every session of the study is made by
# the simulated rig (fingernail.acquisition) — grid type drawn per session from the
# session's seed unless simulation.grid fixes it; seeds derive from study.seed and the
# session id. With data_source: recorded this rule does not exist and data/raw is given.

if SIMULATE:

    rule simulate_session:
        output:
            session=raw("session.json"),
            logs=[raw(f"logs/{trajectory_log_name(k)}") for k in range(1, vocab.REGION_ORDER_LENGTH + 1)],
            images=directory(raw("images")),
            truth=truth("truth.parquet"),
            contours=truth("contours.npz"),
        params:
            seed=config["study"]["seed"],
            simulation=config.get("simulation", {}),
        log:
            log_file("simulate_session"),
        benchmark:
            benchmark_file("simulate_session")
        script:
            "../scripts/simulate_session.py"

# Simulated acquisition: with data_source: simulate, every session of the study is made by
# the simulated rig (fingernail.acquisition) — grid type drawn per session from the
# session's seed unless simulation.grid fixes it; seeds derive from study.seed and the
# session id. With data_source: recorded this rule does not exist and data/raw is given.

if SIMULATE:

    rule identify_rig:
        """Identify the study's rig (static kinematic, inertial) and tune its gains (§2.4.3, A.2)."""
        output:
            rig=RIG_IDENTIFICATION,
            kinematic=report(f"{RESULTS}/rig/kinematic/calibration_views.png", caption="report/rig.rst",
                             category="Chapter 2", subcategory="Rig identification"),
            inertial=report(f"{RESULTS}/rig/inertial/validation.png", caption="report/rig.rst",
                            category="Chapter 2", subcategory="Rig identification"),
            tuning=report(f"{RESULTS}/rig/tuning/steps.png", caption="report/rig.rst",
                          category="Chapter 2", subcategory="Rig identification"),
            finger=report(f"{RESULTS}/rig/tuning/finger_sweep.png", caption="report/rig.rst",
                          category="Chapter 2", subcategory="Rig identification"),
        params:
            seed=config["study"]["seed"],
            identification=PLAN.rig.get("identification", {}),
        resources:
            mem_mb=by_attempt(1500),
            runtime=by_attempt(30),
        log:
            log_file("identify_rig", what="rig"),
        benchmark:
            benchmark_file("identify_rig", what="rig")
        script:
            "../scripts/identify_rig.py"

    rule simulate_session:
        input:
            identification=get_rig_identification,
        output:
            session=raw("session.json"),
            logs=[raw(f"logs/{trajectory_log_name(k)}") for k in range(1, vocab.REGION_ORDER_LENGTH + 1)],
            images=directory(raw("images")),
            truth=truth("truth.parquet"),
            contours=truth("contours.npz"),
            stereo=get_stereo_outputs(),
        params:
            seed=config["study"]["seed"],
            simulation=config.get("simulation", {}),
        resources:
            mem_mb=by_attempt(1500),
            runtime=by_attempt(15),
        log:
            log_file("simulate_session"),
        benchmark:
            benchmark_file("simulate_session")
        script:
            "../scripts/simulate_session.py"

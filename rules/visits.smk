# Later sessions (visits) of calibrated data sets, played through live prediction: each force
# with its 95 % interval, and the re-placement monitor (fingernail/workflow/visits.py).
# `monitoring.visits` names them; with data_source: simulate they are simulated here (the same
# person another day, re-placed before the listed trajectories), a lab records its own into
# {data}/visits/{visit}/raw/. A copy of the study that predicts the study's visits
# (monitoring.visits_data_dir: an adaptive design, rules/adaptive.smk) leaves their recording to it.

visit_raw, visit_truth = PLAN.visit_raw, PLAN.visit_truth

if PLAN.records_visits:

    rule simulate_visit:
        input:
            session=get_session_json,
            identification=get_rig_identification,
        output:
            session=visit_raw("session.json"),
            logs=[visit_raw(f"logs/{trajectory_log_name(k)}") for k in range(1, vocab.REGION_ORDER_LENGTH + 1)],
            images=directory(visit_raw("images")),
            truth=visit_truth("truth.parquet"),
            contours=visit_truth("contours.npz"),
        params:
            seed=config["study"]["seed"],
            simulation=full_grid_simulation(config.get("simulation", {})),
            replace_at=lambda w: PLAN.visit_replace_at(w.visit),
        wildcard_constraints:
            visit=VISIT_PATTERN,
        resources:
            mem_mb=by_attempt(1500),
            runtime=by_attempt(15),
        log:
            log_file("simulate_visit", "_{visit}"),
        benchmark:
            benchmark_file("simulate_visit", "_{visit}")
        script:
            "../scripts/simulate_visit.py"


rule predict_visit:
    input:
        session=visit_raw("session.json"),
        images=visit_raw("images"),
        aam=res(f"aam/{STANDARD}.npz"),
        model=res(f"models/{config['monitoring']['model']}/{STANDARD}.npz"),
        # the settings the data set was registered with, which the visit's frames are registered by
        registration=res(f"registration/{STANDARD}.parquet"),
    output:
        table=res("visits/{visit}.parquet"),
    params:
        variant=STANDARD,
        model=config["monitoring"]["model"],
        intervals=config["monitoring"]["intervals"],
        replace_at=lambda w: PLAN.visit_replace_at(w.visit) if SIMULATE else None,
        registration=config["analysis"]["registration"],
    wildcard_constraints:
        visit=VISIT_PATTERN,
    resources:
        mem_mb=by_attempt(2500),
        runtime=by_attempt(20),
    log:
        log_file("predict_visit", "_{visit}"),
    benchmark:
        benchmark_file("predict_visit", "_{visit}")
    script:
        "../scripts/predict_visit.py"


rule summarize_visits:
    input:
        tables=get_visit_tables,
    output:
        table=study("visits.parquet"),
        csv=report(study("visits.csv"), caption="report/visits.rst", category="Chapter 4",
                   subcategory="Uncertainty"),
        figure=report(study("figures/visits.png"), caption="report/visits.rst", category="Chapter 4",
                      subcategory="Uncertainty"),
    params:
        visits=get_visit_names,
    resources:
        mem_mb=by_attempt(1000),
        runtime=by_attempt(10),
    log:
        log_file("summarize_visits", what="study"),
    benchmark:
        benchmark_file("summarize_visits", what="study")
    script:
        "../scripts/summarize_visits.py"

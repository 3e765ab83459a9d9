# Which physics of the simulated camera limits force prediction: EigenNail on oracle-registered
# sessions simulated with one nuisance effect scaled, all else nominal. `snakemake -j2 sensitivity`;
# not part of `all` (it simulates its own sessions: effects × magnitudes × data sets).


rule compute_sensitivity:
    output:
        points=f"{RESULTS}/sensitivity/points/{{effect}}_{{magnitude}}.parquet",
    params:
        datasets=PLAN.sensitivity_datasets(),
        seed=config["study"]["seed"],
        simulation=full_grid_simulation(config.get("simulation", {})),
        n_splits=config["sensitivity"]["n_splits"],
    wildcard_constraints:
        effect="[a-z_]+",
        magnitude=r"[0-9]+(\.[0-9]+)?",
    resources:
        mem_mb=by_attempt(2000),
        runtime=by_attempt(60),
    log:
        log_file("compute_sensitivity", what="{effect}_{magnitude}"),
    benchmark:
        benchmark_file("compute_sensitivity", what="{effect}_{magnitude}")
    script:
        "../scripts/compute_sensitivity.py"


rule summarize_sensitivity:
    input:
        points=get_sensitivity_points,
    output:
        table=f"{RESULTS}/sensitivity/sensitivity.parquet",
        ranking=report(f"{RESULTS}/sensitivity/ranking.csv", caption="report/sensitivity.rst",
                       category="Simulation", subcategory="Sensitivity"),
        figure=report(f"{RESULTS}/sensitivity/figures/sensitivity.png", caption="report/sensitivity.rst",
                      category="Simulation", subcategory="Sensitivity"),
    resources:
        mem_mb=by_attempt(1000),
        runtime=by_attempt(10),
    log:
        log_file("summarize_sensitivity", what="sensitivity"),
    benchmark:
        benchmark_file("summarize_sensitivity", what="sensitivity")
    script:
        "../scripts/summarize_sensitivity.py"

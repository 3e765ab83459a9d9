# Adaptive calibration sessions (fingernail/workflow/adaptive.py): with adaptive_sessions.designs
# (config/calibration.yaml) the `calibration_efficiency` target records every data set's
# calibration session again with each design, calibrates it with this workflow's own rules and
# predicts the study's later visits with it; the study's own full-grid sessions are the baseline.
# Each design is this workflow loaded again as a module on its own configuration (its data,
# results, logs and benchmarks under the study's: designs/<design>_<share %>/), its rules named
# <design>_<rule>; the study's `all` is not the design's.
from fingernail.workflow.adaptive import (BASELINE, adaptive_designs, comparison_files, design_config, design_dir,
                                         design_name)

ADAPTIVE_DESIGNS = adaptive_designs(config)
ADAPTIVE_OUTPUTS = {k: study(v) for k, v in comparison_files(config).items()}

# one block per design, not a loop: a module's name and its rules' prefix are names in
# Snakemake's syntax, not values

if "random" in ADAPTIVE_DESIGNS:

    module design_random:
        snakefile:
            "../Snakefile"
        config:
            design_config(config, "random")

    use rule * from design_random exclude all as random_*


if "spread" in ADAPTIVE_DESIGNS:

    module design_spread:
        snakefile:
            "../Snakefile"
        config:
            design_config(config, "spread")

    use rule * from design_spread exclude all as spread_*


if "d_optimal" in ADAPTIVE_DESIGNS:

    module design_d_optimal:
        snakefile:
            "../Snakefile"
        config:
            design_config(config, "d_optimal")

    use rule * from design_d_optimal exclude all as d_optimal_*


if "committee" in ADAPTIVE_DESIGNS:

    module design_committee:
        snakefile:
            "../Snakefile"
        config:
            design_config(config, "committee")

    use rule * from design_committee exclude all as committee_*


def get_adaptive_visit_tables(wildcards=None):
    """Each design's visits summary, the study's own (the full grid) first."""
    return [study("visits.parquet")] + [f"{design_dir(RESULTS, design_name(config, d))}/study/visits.parquet"
                                        for d in ADAPTIVE_DESIGNS]


def get_adaptive_session_dirs():
    """Each design's calibration sessions (one per data set), the study's own first."""
    roots = {BASELINE: config["data_dir"],
             **{d: design_dir(config["data_dir"], design_name(config, d)) for d in ADAPTIVE_DESIGNS}}
    return {d: [f"{root}/raw/{s}" for s in PLAN.visit_sessions()] for d, root in roots.items()}


def get_adaptive_comparison():
    """What the comparison of the designs writes (nothing without designs)."""
    return list(ADAPTIVE_OUTPUTS.values()) if ADAPTIVE_DESIGNS else []



if ADAPTIVE_DESIGNS:

    rule compare_adaptive_sessions:
        input:
            visits=get_adaptive_visit_tables(),
            sessions=[f"{d}/session.json" for dirs in get_adaptive_session_dirs().values() for d in dirs],
        output:
            rows=report(ADAPTIVE_OUTPUTS["rows"], caption="report/adaptive_sessions.rst",
                        category="Calibration", subcategory="Adaptive sessions"),
            summary=report(ADAPTIVE_OUTPUTS["summary"], caption="report/adaptive_sessions.rst",
                           category="Calibration", subcategory="Adaptive sessions"),
            groups=ADAPTIVE_OUTPUTS["groups"],
            anova=report(ADAPTIVE_OUTPUTS["anova"], caption="report/adaptive_sessions.rst",
                         category="Calibration", subcategory="Adaptive sessions"),
            tukey=report(ADAPTIVE_OUTPUTS["tukey"], caption="report/adaptive_sessions.rst",
                         category="Calibration", subcategory="Adaptive sessions"),
            figure=report(ADAPTIVE_OUTPUTS["figure"], caption="report/adaptive_sessions.rst",
                          category="Calibration", subcategory="Adaptive sessions"),
        params:
            designs=[BASELINE] + ADAPTIVE_DESIGNS,
            visits=PLAN.visit_names(),
            session_dirs=get_adaptive_session_dirs(),
        resources:
            mem_mb=by_attempt(1000),
            runtime=by_attempt(10),
        log:
            log_file("compare_adaptive_sessions", what="study"),
        benchmark:
            benchmark_file("compare_adaptive_sessions", what="study")
        script:
            "../scripts/compare_adaptive_sessions.py"

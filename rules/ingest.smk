# Ingest: the rig's ASCII logs and the force pixel of every image, in one job per session.


rule ingest_session:
    input:
        session=get_session_json,
        logs=get_session_logs,
        images=get_session_images,
    output:
        log=res("log.parquet"),
        forces=res("forces.parquet"),
    resources:
        mem_mb=by_attempt(1000),
        runtime=by_attempt(10),
    log:
        log_file("ingest_session"),
    benchmark:
        benchmark_file("ingest_session")
    threads: 2
    script:
        "../scripts/ingest_session.py"

# Ingest: the rig's ASCII logs and the force pixel of every image.


rule ingest_logs:
    input:
        session=get_session_json,
        logs=get_session_logs,
    output:
        log=res("log.parquet"),
    resources:
        mem_mb=by_attempt(1000),
        runtime=by_attempt(10),
    log:
        log_file("ingest_logs"),
    benchmark:
        benchmark_file("ingest_logs")
    script:
        "../scripts/ingest_logs.py"


rule decode_forces:
    input:
        session=get_session_json,
        images=get_session_images,
        log=res("log.parquet"),
    output:
        forces=res("forces.parquet"),
    resources:
        mem_mb=by_attempt(1000),
        runtime=by_attempt(10),
    log:
        log_file("decode_forces"),
    benchmark:
        benchmark_file("decode_forces")
    threads: 2
    script:
        "../scripts/decode_forces.py"

# Ingest: the rig's ASCII logs, the force pixel of every image, and every image decoded once.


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


# The images decoded once for the ≈ 35 jobs per data set that read them all (≈ 0.63 GB per
# data set at the default scale), deleted once the last of them has run; `--notemp` keeps
# them. With analysis.decode_once false no job asks for them.
rule decode_images:
    input:
        session=get_session_json,
        images=get_session_images,
        forces=res("forces.parquet"),
    output:
        decoded=temp(directory(res("decoded"))),
    resources:
        mem_mb=by_attempt(500),
        runtime=by_attempt(10),
    log:
        log_file("decode_images"),
    benchmark:
        benchmark_file("decode_images")
    threads: 2
    script:
        "../scripts/decode_images.py"

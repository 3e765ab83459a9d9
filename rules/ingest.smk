# Ingest: the rig's ASCII logs and the force pixel of every image.


rule ingest_logs:
    input:
        session=get_session_json,
        logs=get_session_logs,
    output:
        log=RES + "/log.parquet",
    log:
        "logs/ingest_logs/" + SID + ".log",
    benchmark:
        "benchmarks/ingest_logs/" + SID + ".tsv"
    script:
        "../scripts/ingest_logs.py"


rule decode_forces:
    input:
        session=get_session_json,
        images=get_session_images,
        log=RES + "/log.parquet",
    output:
        forces=RES + "/forces.parquet",
    log:
        "logs/decode_forces/" + SID + ".log",
    benchmark:
        "benchmarks/decode_forces/" + SID + ".tsv"
    threads: 2
    script:
        "../scripts/decode_forces.py"

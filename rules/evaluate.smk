# Evaluation per data set: registration error and validated force prediction.


rule registration_error:
    input:
        textures=RES + "/textures/{variant}.npz",
        registration=RES + "/registration/{variant}.parquet",
        truth=get_truth_files,
    output:
        regerror=RES + "/regerror/{variant}.parquet",
    params:
        truth_dir=get_truth_dir,
        kernel=config["analysis"]["registration_error"],
    log:
        "logs/registration_error/" + SID + "_{variant}.log",
    benchmark:
        "benchmarks/registration_error/" + SID + "_{variant}.tsv"
    script:
        "../scripts/registration_error.py"


rule validate_eigennail:
    input:
        textures=RES + "/textures/{variant}.npz",
    output:
        validation=RES + "/validation/eigennail/{variant}.parquet",
    params:
        seed=config["study"]["seed"],
        session=SID,
        validation=config["analysis"]["validation"],
    log:
        "logs/validate_eigennail/" + SID + "_{variant}.log",
    benchmark:
        "benchmarks/validate_eigennail/" + SID + "_{variant}.tsv"
    script:
        "../scripts/validate_eigennail.py"


rule validate_baseline:
    input:
        session=get_session_json,
        images=get_session_images,
        forces=RES + "/forces.parquet",
        landmarks=RES + "/landmarks/{variant}.parquet",
        textures=RES + "/textures/{variant}.npz",
    output:
        validation=RES + "/validation/eigennail_fixedcrop/{variant}.parquet",
    params:
        seed=config["study"]["seed"],
        session=SID,
        validation=config["analysis"]["validation"],
    log:
        "logs/validate_baseline/" + SID + "_{variant}.log",
    benchmark:
        "benchmarks/validate_baseline/" + SID + "_{variant}.tsv"
    script:
        "../scripts/validate_baseline.py"

# Evaluation per data set: registration error, and every configured force model validated
# over repeated random splits on every configured variant.


rule registration_error:
    input:
        textures=res("textures/{variant}.npz"),
        registration=res("registration/{variant}.parquet"),
        truth=get_truth_files,
    output:
        regerror=res("regerror/{variant}.parquet"),
    params:
        truth_dir=get_truth_dir,
        kernel=config["analysis"]["registration_error"],
    log:
        log_file("registration_error", "_{variant}"),
    benchmark:
        benchmark_file("registration_error", "_{variant}")
    script:
        "../scripts/registration_error.py"


rule validate_model:
    input:
        unpack(get_validation_inputs),
    output:
        validation=res("validation/{model}/{variant}.parquet"),
    params:
        seed=config["study"]["seed"],
        session=SID,
        validation=config["analysis"]["validation"],
    log:
        log_file("validate_model", "_{model}_{variant}"),
    benchmark:
        benchmark_file("validate_model", "_{model}_{variant}")
    script:
        "../scripts/validate_model.py"

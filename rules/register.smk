# Registration: training images, their clicks, landmarks, the AAM and the sequential search.


rule select_training:
    input:
        forces=res("forces.parquet"),
    output:
        training=res("training.parquet"),
    params:
        seed=config["study"]["seed"],
        session=SID,
        core_shear_N=config["analysis"]["training"]["core_shear_N"],
    log:
        log_file("select_training"),
    script:
        "../scripts/select_training.py"


rule annotate_training:
    input:
        session=get_session_json,
        training=res("training.parquet"),
        truth=get_truth_files,
    output:
        annotations=directory(res("annotations")),
    params:
        truth_dir=get_truth_dir,
        allow_simulated=config["analysis"]["simulated_annotator"],
        seed=config["study"]["seed"],
    log:
        log_file("annotate_training"),
    script:
        "../scripts/annotate_training.py"


rule smooth_contours:
    input:
        session=get_session_json,
        images=get_session_images,
        annotations=res("annotations"),
    output:
        landmarks=res("landmarks/{variant}.parquet"),
    params:
        smoothing=config["analysis"]["smoothing"],
    log:
        log_file("smooth_contours", "_{variant}"),
    script:
        "../scripts/smooth_contours.py"


rule build_aam:
    input:
        session=get_session_json,
        landmarks=res("landmarks/{variant}.parquet"),
    output:
        aam=res("aam/{variant}.npz"),
    log:
        log_file("build_aam", "_{variant}"),
    benchmark:
        benchmark_file("build_aam", "_{variant}")
    script:
        "../scripts/build_aam.py"


rule register_images:
    input:
        session=get_session_json,
        images=get_session_images,
        forces=res("forces.parquet"),
        landmarks=res("landmarks/{variant}.parquet"),
        aam=res("aam/{variant}.npz"),
        truth=get_truth_files,
    output:
        registration=res("registration/{variant}.parquet"),
    params:
        truth_dir=get_truth_dir,
        allow_simulated=config["analysis"]["simulated_annotator"],
        seed=config["study"]["seed"],
        registration=config["analysis"]["registration"],
        smoothing=config["analysis"]["smoothing"],
    log:
        log_file("register_images", "_{variant}"),
    benchmark:
        benchmark_file("register_images", "_{variant}")
    script:
        "../scripts/register_images.py"


rule extract_textures:
    input:
        session=get_session_json,
        images=get_session_images,
        registration=res("registration/{variant}.parquet"),
        aam=res("aam/{variant}.npz"),
        forces=res("forces.parquet"),
    output:
        textures=res("textures/{variant}.npz"),
    log:
        log_file("extract_textures", "_{variant}"),
    benchmark:
        benchmark_file("extract_textures", "_{variant}")
    script:
        "../scripts/extract_textures.py"

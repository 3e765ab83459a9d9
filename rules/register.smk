# Registration: training images, their clicks, landmarks, the AAM and the sequential search.


rule select_training:
    input:
        forces=RES + "/forces.parquet",
    output:
        training=RES + "/training.parquet",
    params:
        seed=config["study"]["seed"],
        session=SID,
        core_shear_N=config["analysis"]["training"]["core_shear_N"],
    log:
        "logs/select_training/" + SID + ".log",
    script:
        "../scripts/select_training.py"


rule annotate_training:
    input:
        session=get_session_json,
        training=RES + "/training.parquet",
        truth=get_truth_files,
    output:
        annotations=directory(RES + "/annotations"),
    params:
        truth_dir=get_truth_dir,
        allow_simulated=config["analysis"]["simulated_annotator"],
        seed=config["study"]["seed"],
    log:
        "logs/annotate_training/" + SID + ".log",
    script:
        "../scripts/annotate_training.py"


rule smooth_contours:
    input:
        session=get_session_json,
        images=get_session_images,
        annotations=RES + "/annotations",
    output:
        landmarks=RES + "/landmarks/{variant}.parquet",
    params:
        interpolation=config["analysis"]["smoothing"]["interpolation"],
        snap_radius_px=config["analysis"]["smoothing"]["snap_radius_px"],
    log:
        "logs/smooth_contours/" + SID + "_{variant}.log",
    script:
        "../scripts/smooth_contours.py"


rule build_aam:
    input:
        session=get_session_json,
        landmarks=RES + "/landmarks/{variant}.parquet",
    output:
        aam=RES + "/aam/{variant}.npz",
    log:
        "logs/build_aam/" + SID + "_{variant}.log",
    benchmark:
        "benchmarks/build_aam/" + SID + "_{variant}.tsv"
    script:
        "../scripts/build_aam.py"


rule register:
    input:
        session=get_session_json,
        images=get_session_images,
        forces=RES + "/forces.parquet",
        landmarks=RES + "/landmarks/{variant}.parquet",
        aam=RES + "/aam/{variant}.npz",
        truth=get_truth_files,
    output:
        registration=RES + "/registration/{variant}.parquet",
    params:
        truth_dir=get_truth_dir,
        allow_simulated=config["analysis"]["simulated_annotator"],
        seed=config["study"]["seed"],
        registration=config["analysis"]["registration"],
        interpolation=config["analysis"]["smoothing"]["interpolation"],
        snap_radius_px=config["analysis"]["smoothing"]["snap_radius_px"],
    log:
        "logs/register/" + SID + "_{variant}.log",
    benchmark:
        "benchmarks/register/" + SID + "_{variant}.tsv"
    script:
        "../scripts/register.py"


rule extract_textures:
    input:
        session=get_session_json,
        images=get_session_images,
        registration=RES + "/registration/{variant}.parquet",
        aam=RES + "/aam/{variant}.npz",
        forces=RES + "/forces.parquet",
    output:
        textures=RES + "/textures/{variant}.npz",
    log:
        "logs/extract_textures/" + SID + "_{variant}.log",
    benchmark:
        "benchmarks/extract_textures/" + SID + "_{variant}.tsv"
    script:
        "../scripts/extract_textures.py"

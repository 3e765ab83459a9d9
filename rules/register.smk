# Registration: training images, their clicks, landmarks, the AAM and the sequential search;
# the registrations without an AAM of their own (prior methods, Convert Sides, the oracle).
# Each registration's textures are sampled by its evaluation (rules/evaluate.smk).


rule select_training:
    input:
        forces=res("forces.parquet"),
    output:
        training=res("training.parquet"),
    params:
        seed=config["study"]["seed"],
        session=SID,
        core_shear_N=config["analysis"]["training"]["core_shear_N"],
    resources:
        mem_mb=by_attempt(1000),
        runtime=by_attempt(10),
    log:
        log_file("select_training"),
    benchmark:
        benchmark_file("select_training")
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
    resources:
        mem_mb=by_attempt(1000),
        runtime=by_attempt(10),
    log:
        log_file("annotate_training"),
    benchmark:
        benchmark_file("annotate_training")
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
    resources:
        mem_mb=by_attempt(1000),
        runtime=by_attempt(10),
    log:
        log_file("smooth_contours", "_{variant}"),
    benchmark:
        benchmark_file("smooth_contours", "_{variant}")
    script:
        "../scripts/smooth_contours.py"


rule build_aam:
    wildcard_constraints:
        variant=STANDARD,
    input:
        session=get_session_json,
        landmarks=res("landmarks/{variant}.parquet"),
    output:
        aam=res("aam/{variant}.npz"),
    params:
        aam=get_aam_settings(),
    resources:
        mem_mb=by_attempt(1000),
        runtime=by_attempt(10),
    log:
        log_file("build_aam", "_{variant}"),
    benchmark:
        benchmark_file("build_aam", "_{variant}")
    script:
        "../scripts/build_aam.py"


# The standard AAM stays (it is the data set's model: live prediction loads it); the other
# variants' (≈ 15–37 MB each at the default scale) are temporary, deleted once their
# registration, textures and registration error are written (`--notemp` keeps them).
use rule build_aam as build_variant_aam with:
    wildcard_constraints:
        variant=PLAN.compared_variant_pattern,
    output:
        aam=temp(res("aam/{variant}.npz")),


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
        refined_landmarks=res("landmarks/refined/{variant}.parquet"),
    params:
        truth_dir=get_truth_dir,
        allow_simulated=config["analysis"]["simulated_annotator"],
        seed=config["study"]["seed"],
        registration=config["analysis"]["registration"],
        smoothing=config["analysis"]["smoothing"],
    resources:
        mem_mb=by_attempt(2000),
        runtime=by_attempt(20),
    log:
        log_file("register_images", "_{variant}"),
    benchmark:
        benchmark_file("register_images", "_{variant}")
    script:
        "../scripts/register_images.py"


rule register_prior_method:
    input:
        session=get_session_json,
        images=get_session_images,
        forces=res("forces.parquet"),
        landmarks=res(f"landmarks/{vocab.STANDARD_VARIANT}.parquet"),
    output:
        registration=res("registration/{method}.parquet"),
    wildcard_constraints:
        method="|".join(vocab.PRIOR_METHODS),
    params:
        seed=config["study"]["seed"],
        settings=config["analysis"]["prior_methods"],
        frame_tolerance_px=config["analysis"]["registration"]["frame_tolerance_px"],
    resources:
        mem_mb=by_attempt(1000),
        runtime=by_attempt(20),
    log:
        log_file("register_prior_method", "_{method}"),
    benchmark:
        benchmark_file("register_prior_method", "_{method}")
    script:
        "../scripts/register_prior_method.py"


rule register_marks_3d:
    input:
        session=get_session_json,
        images=get_session_images,
        stereo=get_stereo_images,
        forces=res("forces.parquet"),
        landmarks=res(f"landmarks/{vocab.STANDARD_VARIANT}.parquet"),
    output:
        registration=res(f"registration/{vocab.MARKS_METHOD}.parquet"),
    params:
        settings=config["analysis"]["marks_3d"],
        frame_tolerance_px=config["analysis"]["registration"]["frame_tolerance_px"],
    resources:
        mem_mb=by_attempt(1000),
        runtime=by_attempt(20),
    log:
        log_file("register_marks_3d", f"_{vocab.MARKS_METHOD}"),
    benchmark:
        benchmark_file("register_marks_3d", f"_{vocab.MARKS_METHOD}")
    script:
        "../scripts/register_marks_3d.py"


rule convert_registration:
    input:
        session=get_session_json,
        registration=res(f"registration/{vocab.STANDARD_VARIANT}.parquet"),
    output:
        registration=res("registration/convert_sides.parquet"),
    params:
        interpolation=config["analysis"]["conversion_interpolation"],
        frame_tolerance_px=config["analysis"]["registration"]["frame_tolerance_px"],
    resources:
        mem_mb=by_attempt(1000),
        runtime=by_attempt(10),
    log:
        log_file("convert_registration", "_convert_sides"),
    benchmark:
        benchmark_file("convert_registration", "_convert_sides")
    script:
        "../scripts/convert_registration.py"


rule register_oracle:
    input:
        session=get_session_json,
        forces=res("forces.parquet"),
        truth=get_truth_files,
    output:
        registration=res("registration/oracle.parquet"),
    params:
        truth_dir=get_truth_dir,
        frame_tolerance_px=config["analysis"]["registration"]["frame_tolerance_px"],
    resources:
        mem_mb=by_attempt(1000),
        runtime=by_attempt(20),
    log:
        log_file("register_oracle", "_oracle"),
    benchmark:
        benchmark_file("register_oracle", "_oracle")
    script:
        "../scripts/register_oracle.py"

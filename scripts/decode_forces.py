"""Snakemake script of rule decode_forces: pixel (1,1) of every image -> forces.parquet."""

import pyarrow.parquet as pq

from fingernail.ingest import decode_session_forces
from fingernail.io import read_session
from fingernail.io.atomic import write_parquet
from fingernail.workflow import rule_logging

with rule_logging(snakemake.log[0]) as log:  # noqa: F821 (injected by Snakemake)
    session = read_session(snakemake.input.session)  # noqa: F821
    result = decode_session_forces(session, pq.read_table(snakemake.input.log), workers=snakemake.threads)  # noqa: F821
    write_parquet(snakemake.output.forces, result.table)  # noqa: F821
    log.info("%s: decoded %d images; %d flagged (|decoded - logged| > %.4f N in some axis)",
             session.id, len(result.table), result.n_flagged, result.tolerance_N)
    if result.n_flagged:
        flagged = result.table.loc[result.table["mismatch"], "file"].tolist()
        log.warning("flagged images: %s", ", ".join(flagged))

"""The Snakemake workflow's rule functions, one module per rule file of ``rules/``.

Each rule's ``script:`` under ``scripts/`` unpacks ``snakemake.input/output/params`` and calls
one function here inside :func:`.rulelog.rule_logging`; the function reads the rule's inputs,
calls the library and writes the outputs atomically, so every stage also runs (and is tested)
without Snakemake:

- :mod:`.simulate` — ``simulate_session``;
- :mod:`.ingest` — ``ingest_logs``, ``decode_forces``;
- :mod:`.register` — ``select_training``, ``annotate_training``, ``smooth_contours``,
  ``build_aam``, ``register``, ``extract_textures``;
- :mod:`.evaluate` — ``registration_error``, ``validate``;
- :mod:`.study` — ``summarize``.
"""

# Workflow profile: Snakemake reads it whenever it runs this workflow from the repository's
# directory (from elsewhere, pass --workflow-profile /path/to/fingernail/profiles/default).
# After a crash (kill, power cut) the same command resumes: jobs cut off mid-way left their
# outputs marked incomplete, and these are recomputed instead of stopping the run. A killed
# run also leaves its lock behind: `snakemake --unlock` first (README, "Interrupted runs").
rerun-incomplete: true

"""The study across data sets: the summary table and confidence intervals (:mod:`.summary`)
and the figures (:mod:`.figures`)."""

"""sebic.report: figures and reports built on the model, optimiser and learner (matplotlib, Agg)."""

"""The vamat cell: launcher, orchestrator, recorder and bag player."""

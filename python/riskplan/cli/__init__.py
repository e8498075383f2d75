"""The `riskplan` command line."""

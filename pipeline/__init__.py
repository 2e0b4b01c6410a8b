"""Commands, experiment protocols, logs, tables, figures and recordings."""

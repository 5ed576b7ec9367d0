"""Reports: run, write and draw for the commands (seed 001, studies, gallery), and tables."""

"""The tools: the command line, tuning, sweeps, identification, video, plots and run folders."""

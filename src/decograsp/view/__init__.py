"""Views of the running loop (optional extras): Rerun, live and recorded."""

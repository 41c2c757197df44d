"""Behaviour policies that make the offline datasets: task-conditioned SAC for the MuJoCo families."""

"""Offline datasets: Minari storage (store), collection from the zoo (collect), Lightning data modules."""

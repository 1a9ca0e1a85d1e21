"""Trainers of the study's models (deep-learning zoo, RL, crash predictor) and their data sets."""

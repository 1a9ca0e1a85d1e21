"""Torch modules of the study (digital-twin / assistant networks and the crash predictor)."""

# Stacked-GRU crash predictor (Wang et al. 2022) gating the assistant:
#   triggered = (p_crash > threshold ∧ |θ| > safe_deg) ∨ |θ| > danger_deg
# Train it first: python -m vip.train model=crash/gru profile=paper   (or profile=quick)
name: gru
_target_: vip.policies.crash.gru_crash_predictor
model: models:/vip-crash-gru@${profile}   # the run's training profile's version (profile=paper: @paper)
threshold: 0.8                  # strict >
safe_deg: 12.0
danger_deg: 15.0
# gated: evaluated (at 50 Hz) only where it can change the decision, 12° < |θ| ≤ 15°; other steps
# are logged as NaN (not evaluated). always: every 50-Hz update (full probability traces).
evaluate: gated

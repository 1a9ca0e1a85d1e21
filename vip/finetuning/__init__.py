"""Fine-tuning a study assistant on its session-1 coaching disagreements (paper §5.2).

Input: every finished session-1 coaching trial whose assistant is the study assistant being
fine-tuned (a key of `study.assistants`), i.e. all people who coached that model
(`samples`). The training target is, by default, the model's action with the person's
direction, −model_action (REF's study notebook, for every model kind); `target: human` uses the
person's raw input instead (REF's interactive tool, DL models).

How, by kind (`study.assistants.<key>.kind`; `fits`):
* rl (SAC, DDPG, SAC-BC, DDPG-BC): behaviour cloning of the SB3 actor on (obs [cos θ, sin θ, ω]
  of the newest window row → target), MSE, the optimiser and budget of `bc`;
  rebuilt trainable from its stored state dicts.
* sac_airl: further AIRL rounds (imitation) with the loaded SAC as generator and a fresh shaped
  reward net; demonstrations are the samples with next states from one env step with the target
  action (REF). `airl`.
* dl: ordinary supervised fine-tuning of the registered torch regressor (Huber loss on its own
  normalised targets, Adam), run in the engine through `vip.policies.dl`.
* pd: the analytic PD assistant's gains, refit by ridge regression of the targets on −[θ, ω]
  shrunk toward the original gains (`pd.ridge`), so a handful of disagreements cannot flip it.
(Budgets: conf/finetuning/default.yaml.)

Every kind registers a new version of the assistant's registered model with alias `hitl`
(`registration`; PD assistants get a registered model `vip-pd-<label>`, gains in the version's
tags, which `vip.policies.pd_registry.registered_pd` rebuilds), and logs to one MLflow run the
number of samples and people, the fit's loss before/after, and the solo performance (crashes,
mean |θ|) of the original and of the fine-tuned assistant flying alone in the engine
(`assistant.finetune`, the whole step; `python -m vip.finetune` runs it).
"""

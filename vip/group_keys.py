"""The keys that make a job a cell group: one list per config group (vip.config.group_members).

A module of its own, importing nothing, because Hydra imports every plugin whenever an app
starts and vip's sweeper (hydra_plugins.vip_sweeper) reads these keys: vip.config costs ~1 s.
"""
# config group → the key listing its options (a cell group's cells: their product, in this order)
GROUP_KEYS = {"pilot": "pilots", "assistant": "assistants", "response": "responses"}

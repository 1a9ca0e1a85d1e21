"""The pilot selection (`python -m vip.select_pilots`): which zoo networks are the digital twins.

One idea per module, lowest first: fidelity (how near a twin flies to its people), choose
(k-means over the zoo's solo flights, one exemplar per group), fit (VIP twins, the assistant
instance, role versions and their twin cards), summary (the Markdown report), resume (a
selection with the inputs of a FINISHED one is skipped), stages (typed settings and the order
the stages run in).
"""

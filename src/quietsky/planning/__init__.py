"""Tactical planning with global information: a layer assignment that includes the noise
metric, solved as a MILP (an upper bound for decentralised RL) or greedily.

* :mod:`quietsky.planning.problem`: costs per (flight, layer) and separation windows;
* :mod:`quietsky.planning.solve`: the MILP (HiGHS through SciPy), DSATUR greedy, the
  independent objective check;
* :mod:`quietsky.planning.plan`: ``plan.json`` files and the policy that flies them.
"""

"""The optimised planner: each motion between stops refined by a CasADi/IPOPT NLP."""

"""Planners for the pursuit env: OMPL RRT path sampling, SMC core and nested-reasoning agents."""

"""Shared by the study tests."""

#: a short circle (0.2 s of the paper's circle at 8 rad/s): a run takes about 0.2 s here
SHORT = """
scenario = "circle"
seed = 5
worst = {worst}
{head}
[set]
duration = 0.2
"path.w" = 8.0
[factors]
"plant.payload.mass" = {{ dist = "uniform", low = 0.0, high = 6.0 }}
"plant.friction_scale" = {{ dist = "log-uniform", low = 0.5, high = 2.0 }}
{factors}
"""


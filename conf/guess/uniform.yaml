# Random initial guess: every decision variable uniform in a range, clipped to its bounds;
# joint angles, torso pitch and dt are uniform within their bounds (narrowed by dt). The
# ranges are the schema's defaults (pipeline/config.py, GuessConfig), keyed by the variable
# blocks' names (pipeline/names.py).
name: uniform

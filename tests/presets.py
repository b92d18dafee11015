"""Override lists shared by the test modules (plain data; pytest puts tests/ on sys.path).

Every preset runs the default method and formulation; they differ only in mesh and in how
many of the default method's stages run.
"""

# the default method (explore, then polish at twice the intervals) at a small mesh
DEFAULT_SMALL = ["nodes=[7,7,7,3]"]

# the default method's first stage alone at that mesh (conf/method/one_stage.yaml): the
# cheapest verified solve, for the runner's, store's and analysis' mechanics
SMALL = ["nodes=[7,7,7,3]", "method=one_stage"]

# the default method's first stage alone (its own rows: none of the polish's), the start
# the default method polishes
EXPLORE_SMALL = ["nodes=[7,7,7,3]", "method.stages=[{name: explore, start: guess}]"]

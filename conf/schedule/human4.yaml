# The paper's contact sequence from human data (Fig. 2), stance leg A, swing leg B.
# Modes: active (eq. 13), inactive (eq. 14), guard (inactive, eq. 15 at the domain's last
# node, and active in the next domain). Impacts, impulses and every contact bound are
# derived from this table (pipeline/schedule.py); nothing else restates it.
name: human4
contacts: [A_heel, A_toe, B_heel, B_toe]
domains:
  - {name: flat_foot,   nodes: 21, modes: {A_heel: active,   A_toe: active, B_heel: inactive, B_toe: inactive}}
  - {name: heel_off,    nodes: 21, modes: {A_heel: inactive, A_toe: active, B_heel: guard,    B_toe: inactive}}
  - {name: heel_strike, nodes: 21, modes: {A_heel: inactive, A_toe: active, B_heel: active,   B_toe: guard}}
  - {name: toe_strike,  nodes: 5,  modes: {A_heel: inactive, A_toe: active, B_heel: active,   B_toe: active}}
# End of the last domain: A's toe lifts off (no impact), the legs swap, the step repeats.
relabel: {A: B, B: A}

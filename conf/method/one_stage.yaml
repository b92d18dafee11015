# One stage: the regularised COT from the random guess, power at the nodes, with the
# torque-rate and acceleration-band rows (the verifier checks the torque rate either way).
name: one_stage
stages:
  - {name: explore, start: guess, rows: [torque_rate, acceleration_band]}

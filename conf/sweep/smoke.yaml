# A few-minute sweep: 4 seeds (conf/experiment/smoke.yaml adds the reduced node counts).
name: smoke
seeds: 4

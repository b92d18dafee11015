# A sweep: seeds 0 .. seeds-1 of random initial guesses on each terrain; every key is the
# schema's default (pipeline/config.py, SweepConfig). Named variants, one sub-run each in
# ${paths.runs}/<name>/<variant>/ with its own config hash: conf/experiment/speed.yaml.
name: default

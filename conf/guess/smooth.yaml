# Random but smooth in time, as practitioners often seed collocation: per domain, `knots`
# values of every node variable drawn in the ranges of conf/guess/uniform.yaml at evenly
# spaced times and interpolated (PCHIP, no overshoot) over the domain's nodes; per-domain and
# scalar variables (Delta t, impulses, step length) uniform as in uniform.yaml.
name: smooth
kind: smooth
knots: 4

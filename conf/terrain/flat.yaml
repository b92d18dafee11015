name: flat
slope: 0.0
stair_height: 0.0
friction: 0.6

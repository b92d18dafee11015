# Table II: level ground. Flat ground is the schema's default terrain (pipeline/config.py,
# TerrainConfig); every other terrain file lists only how it differs from it.
name: flat

# The test world is the model itself (every range zero).
name: sim

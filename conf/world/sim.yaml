# The test world is the model itself (every range zero): the schema's defaults, WorldRanges'
# own (mcexp.core.world).

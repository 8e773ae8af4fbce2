# @package _global_
# Dual-arm single peg-in-hole (Table I, peg-in-hole rows). Every other task.* key is the
# schema's default, SceneParams' field of the same name (mcexp.sim.scene): a 78 mm peg,
# μ = 0.6 on the pads, μ_hole = 0.5, 1 mm clearance, 20 mm insertion, squeeze 25 mm.
task:
  name: pih

hydra:
  sweeper:
    params:
      task.chamfer_ratio: 0.385,0.256,0.128
      method: base,robust
      seed: 0,1,2

"""MuJoCo: the parametric scenes (:mod:`.scene`), batched rollouts and their slow twin
(:mod:`.rollout`), success judged from a rollout (:mod:`.success`) and offscreen rendering
(:mod:`.render`).

Imports :mod:`mcexp.core` only.
"""

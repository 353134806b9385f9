"""Shipped configuration files, installed as the package `armik_config`.

`body.toml` (the arm and its joint limits), `swivel_prior.toml` (the `human` method's prior),
`rig.toml`, `rig-ax12.toml` and `two_arms.toml` (rigs: the default mixed X-series arm, an AX-12A
arm, two arms with grippers).
"""

"""Shipped configuration files (rig.toml, body.toml); installed as the package `armik_config`."""

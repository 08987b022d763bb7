"""Training configs, one folder per world and one ``<method>.json`` per method; shipped as ``plato_lerobot.configs``."""

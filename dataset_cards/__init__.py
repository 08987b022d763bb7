"""Dataset card templates, one ``<world>.md`` per world; shipped as ``plato_lerobot.dataset_cards``."""

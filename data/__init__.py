"""The package's data: ``materials.toml``, calibration targets, committed results.

The names below are facts about ``materials.toml`` that commands need before anything
heavy is imported (``--help`` must not load the engines).
"""

#: The rock of stated, uncalibrated values: the base every calibration starts from.
PLACEHOLDER_MATERIAL = "siltstone_placeholder"
#: The material of the paper job and of every command's default.
DEFAULT_MATERIAL = PLACEHOLDER_MATERIAL

"""The package's data: ``materials.toml``, calibration targets, committed results.

The names below are facts about that data which commands need before anything heavy is
imported (``--help`` must not load the engines).
"""

#: The rock of stated, uncalibrated values: the base every calibration starts from.
PLACEHOLDER_MATERIAL = "siltstone_placeholder"
#: The material of the paper job and of every command's default: the siltstone calibrated by
#: `shapematters calibrate` (`calibration/siltstone/`).
DEFAULT_MATERIAL = "siltstone"
#: Packings per specimen by default: the speed-accuracy study's replicate rule at the
#: default resolution, read from the committed study table ``study/study_table.csv`` (the
#: fewest packing seeds whose standard error of a specimen's F_f is below a third of the
#: between-specimen SD, static and impact at 12 across; every answer of the rule is in
#: ``benchmarks/results/study_defaults.json``; ``tests/backends/test_guard_rails.py`` holds
#: this number to the rule on the table).
DEFAULT_REPLICATES = 5
#: Packings per specimen of a quick look (``paper --quick``): one, so each specimen's F_f
#: carries the whole packing-seed spread.
QUICK_REPLICATES = 1

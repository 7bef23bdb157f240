"""Function approximation for CRAs (Bester 2024, Sections 4.6, 5.4, 6.4.2) on Stable-Baselines3.

The only torch/SB3 importers in cra-lang: nothing the CLI loads at startup imports this package.
"""

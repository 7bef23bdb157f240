"""Analysis of counting reward automata: emulating reward machines (Theorem 5), complexity
(Theorems 6-7, Figures 4.6-4.7), trap-state CRAs (Definition 4), configuration graphs
(Definition 5), reward-shaping potentials (Algorithms 7-8) and trace equivalence.

Each concept is its own module; nothing heavy (networkx, radon, matplotlib) is imported here.
"""

"""Ease-of-reach score (Abolghasemi, seed 001 ch. 3): where to place a mobile base to grasp a cup.

``scene`` (seeded cup + 1-9 cuboid scenes, the project's arm on a translating base), ``cdgt``
(brute-force CDGT / ERS with mink IK and OMPL RRT-Connect), ``features`` (L1, L2, theta, L3, force
field), ``estimator`` (200 bagged CART trees, skops), ``evaluate`` (ARE, error types), ``dataset``
(resumable labels on disk), ``report``, ``plots`` and ``cli`` (``lerobot-lang ers ...``).
"""

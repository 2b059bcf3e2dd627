"""Reinforcement-learning fine-tuning (IL + A2C with the shaped reward) for the rvlnbert policy."""

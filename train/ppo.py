"""PPO training on the peg-in-hole env: not yet available (see the training issue)."""

if __name__ == "__main__":
    print("train/ppo.py: not yet available")

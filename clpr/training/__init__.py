"""Training-time data: augmentation, the replay memory and its policies, the mixing of a step's
data with the memory, and the pair batches the engine trains on."""

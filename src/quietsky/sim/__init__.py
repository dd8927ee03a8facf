"""The batched flight simulator: state, motion models, traffic, neighbour list, recorders."""

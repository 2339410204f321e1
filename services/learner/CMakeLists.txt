# The learning core (LibTorch) arrives with the learning issue.

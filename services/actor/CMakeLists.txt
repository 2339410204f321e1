# The actor service arrives with the learning issue.

"""The bottom floor: array checks, underflow-safe norms and banded-matrix storage, used by every room
above it. Imports nothing of the package."""

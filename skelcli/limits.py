"""Size limits that bound memory before anything is allocated (one place for each)."""

MAX_MATRICES = 20_000_000  # frames × nodes of one request: ~2.5 GB of float64 4×4 matrices
MAX_TEXT_MATRICES = 1_000_000  # table/json/csv print ~10-25 µs per matrix; npy goes to MAX_MATRICES
CHECK_BATCH_MATRICES = 200_000  # frames × joints per animation batch of `check`'s world-frame rules

"""Speed measurements that the command line runs (``qlearn bench``): each side by side
with its baseline in one process, reported as ratios."""

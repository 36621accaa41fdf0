"""``taskqp experiment``: the paper's experiments as repeatable runs over Zenoh, measured from the
simulator's ground truth (``interface.truth.*`` log columns). Knows plugins only by their YAML type
and their log columns, like any controller YAML does."""

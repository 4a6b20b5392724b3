"""Analysis of a run, from its result arrays: metrics and the a-priori certificate."""

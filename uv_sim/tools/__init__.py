"""The tools that run whole systems: the scenario runner and its monitor, the replay, the bag
recorder, player and reindexer, and the plots.  They import the simulator (``uv_sim``) and the
nodes; nothing in ``uv_sim`` itself imports them.
"""

"""Vehicle simulator, fake radar, scenes, shared node helpers and the scenario runner."""

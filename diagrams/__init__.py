"""Everything Drake: the grasp station, its LeafSystems, rollouts, evaluation and the CLI."""

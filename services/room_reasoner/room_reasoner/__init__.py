"""HRO room reasoner: LM-scored room distributions and target affinities."""

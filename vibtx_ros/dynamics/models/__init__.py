"""Substructure models built from config: tractor, three-point linkages, trailed machine."""

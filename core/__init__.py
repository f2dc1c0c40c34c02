"""ALAN Lab's science: kitchens, change metric, world model, planning, exploration, goal reaching."""

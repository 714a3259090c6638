"""The page builders of the generic result kinds (orbit, floquet, continuation), named by their registry entries."""

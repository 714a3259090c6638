"""The page builders of Cargo's kinds (one module per family of kinds), named by their registry entries."""

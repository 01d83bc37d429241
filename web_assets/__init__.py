"""Data only: what the console serves besides viser's own client (brand, help, pages)."""

"""The nominal models measured against MuJoCo, and their report."""

"""The claim map: where the paper's claims hold across conditions, on paired seeds."""

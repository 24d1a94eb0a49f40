"""Input checks shared by every layer (placeholder until the validation helpers move here)."""

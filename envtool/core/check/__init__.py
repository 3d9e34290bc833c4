"""Asset validation rules, grouped by asset kind."""

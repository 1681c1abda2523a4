"""Parameter studies that reproduce (and check) the study's findings (MODEL.md section 8)."""

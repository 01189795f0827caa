"""Model A: UAV collaborative search (IM-CSPH), DESIGN section 3."""

"""Model A: UAV collaborative search (IM-CSPH), docs/design.md §3."""

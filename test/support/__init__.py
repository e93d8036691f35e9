"""Helpers shared by test modules (imported as ``support.<module>``; not tests themselves)."""

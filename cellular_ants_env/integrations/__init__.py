"""Adapters to third-party training frameworks that need more than the PettingZoo API
(each imports its framework, installed separately: see the README's "Use with your library")."""

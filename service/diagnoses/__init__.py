"""Diagnoses of records (run, re-run, list), trends per measurement point, and the SQL
store of simulated signature libraries."""

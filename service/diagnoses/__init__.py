"""Diagnoses of records (run, re-run, list, the durable queue), records with their latest
diagnosis, trends per measurement point, and the SQL store of simulated signature
libraries."""

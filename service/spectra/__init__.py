"""Envelope spectra of stored records, as JSON arrays and as PNG plots."""

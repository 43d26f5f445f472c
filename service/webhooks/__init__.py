"""Webhooks: endpoints an organization registers, a durable outbox, signed deliveries."""

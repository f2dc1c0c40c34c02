"""The HTTP API under ``/api``: one router per resource."""

"""The hook ``mars serve --vehicle URL`` looks for: ``attach(service, urls)``, an async context manager that
flies the service's missions with the vehicles on ``urls`` (it is :func:`api.vehicles.attach`)."""

from api.vehicles import attach

__all__ = ["attach"]

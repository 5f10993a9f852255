"""Pydantic models of the HTTP API (the only place pydantic is used), each with an example for the OpenAPI,
by what they describe: :mod:`~api.schemas.fields` (the shared field types), :mod:`~api.schemas.missions`
(a mission, its creation and its commands), :mod:`~api.schemas.inputs` (readings and the person's actions),
:mod:`~api.schemas.guidance` (what the person is shown, and whose turn it is), :mod:`~api.schemas.status`
(events, metrics, vehicles, health, errors).
"""

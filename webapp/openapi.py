"""The OpenAPI document with the error answers in it: every refusal the routes send is an
HTTPException, `{"detail": "<a sentence>"}`, so each documented error status that has no
schema of its own gets that one (a client, or schemathesis, can check the body it gets), and
every operation that takes a body documents the 400 of a body that cannot be read. A 422
is either FastAPI's list of field errors (a parameter of the wrong type or out of its range,
or "the body is not valid JSON") or a route's own sentence (a value the route itself
refused): both are documented."""

from __future__ import annotations

from typing import Any

from fastapi import FastAPI
from fastapi.openapi.utils import get_openapi
from pydantic import BaseModel, Field

ERROR_REF = "#/components/schemas/Error"


class Error(BaseModel):
    """A refused request: what was wrong, in a sentence a user can act on."""

    detail: str = Field(description="what was wrong, and what to do about it")


def document_errors(app: FastAPI) -> None:
    """Make app.openapi() return the document with the Error schema on its error answers."""

    def openapi() -> dict[str, Any]:
        if app.openapi_schema is None:
            doc = get_openapi(title=app.title, version=app.version, description=app.description, routes=app.routes)
            app.openapi_schema = with_errors(doc)
        return app.openapi_schema

    app.openapi = openapi  # type: ignore[method-assign]


def with_errors(doc: dict[str, Any]) -> dict[str, Any]:
    schemas = doc.setdefault("components", {}).setdefault("schemas", {})
    schemas["Error"] = Error.model_json_schema()
    for operations in doc.get("paths", {}).values():
        for operation in operations.values():
            responses = operation.get("responses", {})
            if "requestBody" in operation:
                responses.setdefault("400", {"description": "the body cannot be read: not text (so not JSON), "
                                                            "or not the form it must be"})
            for status, response in responses.items():
                if status[:1] in "45" and "content" not in response:
                    response["content"] = {"application/json": {"schema": _error_schema(status, schemas)}}
    return doc


def _error_schema(status: str, schemas: dict[str, Any]) -> dict[str, Any]:
    if status == "422" and "HTTPValidationError" in schemas:
        return {"anyOf": [{"$ref": "#/components/schemas/HTTPValidationError"}, {"$ref": ERROR_REF}]}
    return {"$ref": ERROR_REF}

"""RFC 9457 problem details, the body of every error response."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field

__all__ = ["FieldError", "Problem", "ValidationProblem"]


class Problem(BaseModel):
    """`application/problem+json` (RFC 9457). `type` is a URI reference that names the
    kind of problem (`GET` it for a description); `detail` says what to fix."""

    model_config = ConfigDict(
        extra="allow",
        json_schema_extra={
            "examples": [
                {
                    "type": "/problems/no-route",
                    "title": "No conflict-free route",
                    "status": 409,
                    "detail": "no conflict-free route from 1 to 8: the goal is held with no end "
                    "by 'AGV1' (route); release it first",
                    "instance": "/v1/maps/paper-8x8/routes",
                }
            ]
        },
    )

    type: str = Field(description="URI reference of the problem type.")
    title: str = Field(description="Short summary of the problem type.")
    status: int = Field(description="The HTTP status code.")
    detail: str = Field(description="What went wrong here, and what to do about it.")
    instance: str | None = Field(None, description="The request path.")


class FieldError(BaseModel):
    loc: list[str | int] = Field(description="Where: `body`, `query`, `path` or `header`, "
                                 "then the field names (and list indexes).")
    msg: str = Field(description="What is wrong with it.")
    type: str = Field(description="pydantic's error type.")


class ValidationProblem(Problem):
    """A request that does not match the schema: `errors` names every field at fault."""

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {
                    "type": "/problems/validation-error",
                    "title": "Request validation failed",
                    "status": 422,
                    "detail": "body.goal: Field required",
                    "instance": "/v1/maps/paper-8x8/routes",
                    "errors": [{"loc": ["body", "goal"], "msg": "Field required",
                                "type": "missing"}],
                }
            ]
        }
    )

    errors: list[FieldError] = Field(default_factory=list)

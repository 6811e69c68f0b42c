"""JSON request bodies: ``JSONBodyRoute``, the route class of the routers that take one.

FastAPI's own reading of a body lets through what is valid JSON but not Unicode text (a
``\\ud800`` escape: half of a UTF-16 pair), which then failed wherever the text was
encoded again, to store the job or to answer an error that echoed it (500); it answers a
body that is not UTF-8, nests past the parser's recursion limit or has an integer of more
than 4300 digits with a bare 400 "There was an error parsing the body"; and it reads a
body sent without ``Content-Type: application/json`` as a string, refused with "Input
should be a valid dictionary". Here each is refused before validation and says why:
the parse problems as FastAPI's 422 ``json_invalid`` (the reason in ``ctx.error``, as
for malformed JSON), a body of another content type with 415.
"""

from __future__ import annotations

import json
import sys

from fastapi import HTTPException, Request, Response, status
from fastapi.routing import APIRoute


def _lone_surrogate(obj, path: str = "") -> str | None:
    """The dotted path of the first key or string in ``obj`` that is not Unicode text."""
    if isinstance(obj, str):
        try:
            obj.encode("utf-8")
        except UnicodeEncodeError:
            return path or "(body)"
        return None
    if isinstance(obj, dict):
        items = obj.items()
    elif isinstance(obj, list):
        items = enumerate(obj)
    else:
        return None
    for key, value in items:
        where = f"{path}.{key}" if path else str(key)
        if isinstance(key, str) and _lone_surrogate(key) is not None:
            return where
        found = _lone_surrogate(value, where)
        if found is not None:
            return found
    return None


def parse_json_body(body: bytes):
    """The body as JSON; :class:`json.JSONDecodeError` naming the problem otherwise."""
    try:
        text = body.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise json.JSONDecodeError(f"the body is not UTF-8 text ({exc.reason} at byte {exc.start})",
                                   "", 0) from None
    try:
        data = json.loads(text)
    except RecursionError:
        raise json.JSONDecodeError("arrays or objects nested too deep for the parser", text, 0) from None
    except json.JSONDecodeError:
        raise
    except ValueError:  # the only other error of json.loads: int() of too many digits
        raise json.JSONDecodeError(f"a number has more than {sys.get_int_max_str_digits()} digits", text, 0) from None
    # A strict UTF-8 decode yields no surrogates: only a \u escape can make one.
    if "\\u" in text:
        where = _lone_surrogate(data)
        if where is not None:
            where = where.encode("utf-8", "backslashreplace").decode()
            raise json.JSONDecodeError(f"{where}: a \\u escape of a lone UTF-16 surrogate is not Unicode text",
                                       text, text.index("\\u"))
    return data


def media_type(content_type: str) -> str:
    """The media type of a Content-Type header value, lower case, without parameters."""
    return content_type.split(";")[0].strip().lower()


def is_json_content_type(content_type: str) -> bool:
    """Whether a Content-Type header value declares JSON (``application/json``, ``...+json``)."""
    ctype = media_type(content_type)
    return ctype == "application/json" or ctype.endswith("+json")


class _JSONBodyRequest(Request):
    async def json(self):
        if not hasattr(self, "_json"):
            self._json = parse_json_body(await self.body())
        return self._json


class JSONBodyRoute(APIRoute):
    """An APIRoute whose JSON body is read by :func:`parse_json_body` and whose body, if it
    takes one, must be declared JSON (415 otherwise)."""

    def get_route_handler(self):
        handler = super().get_route_handler()
        takes_body = self.body_field is not None

        async def route_handler(request: Request) -> Response:
            if takes_body:
                content_type = request.headers.get("content-type", "")
                if not is_json_content_type(content_type):
                    ctype = media_type(content_type)
                    raise HTTPException(status.HTTP_415_UNSUPPORTED_MEDIA_TYPE,
                                        detail=f"the body must be JSON sent with Content-Type: application/json "
                                               f"(got {ctype or 'no Content-Type'!r})")
            return await handler(_JSONBodyRequest(request.scope, request.receive, request._send))

        return route_handler

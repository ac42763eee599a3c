"""One router per resource.

Handlers that act (POST, PUT, DELETE) are plain functions, not coroutines: FastAPI runs them
in its thread pool, so one that waits for the session's lock (a control cycle in progress)
or parses an uploaded file never holds up the event loop, which serves every viewer's
websocket. Handlers that only read stay coroutines.
"""

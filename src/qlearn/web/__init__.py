"""``qlearn serve``: a local web page to play the agent, watch Q-learning learn and look
inside the table (FastAPI on uvicorn, the ``web`` extra). A surface: it imports the
core and the apps, and only the CLI imports it.

app.py the application and its API; sessions.py each browser's own state, bounded;
games.py tic-tac-toe; training.py the runs the page watches; taxi.py Taxi's episodes;
static/ the page itself.
"""

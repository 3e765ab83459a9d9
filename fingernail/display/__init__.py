"""The subject's display (dissertation §2.3.2, fig. 2.4) as a live local web page.

``view`` (what is drawn and what a subject reads off it), ``feed`` (the frames the session
runner publishes, paced to the wall clock), ``server`` (standard-library HTTP server with
server-sent events), ``static/`` (the page).
"""

from fingernail.display.feed import DisplayFeed, DisplayFrame, SessionDisplay
from fingernail.display.server import DisplayServer, serving
from fingernail.display.view import DisplayView, display_view, subject_reading

__all__ = ["DisplayFeed", "DisplayFrame", "DisplayServer", "DisplayView", "SessionDisplay", "display_view",
           "serving", "subject_reading"]

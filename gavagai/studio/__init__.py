"""The teaching studio: a person teaches the arm in the browser (``gavagai studio``).

A local web server (Starlette on uvicorn) and one page of plain HTML, CSS and
JavaScript. The teacher sets a context (a word typed and spoken by eSpeak NG or
recorded from the microphone, a gesture drawn or picked from the LASA shapes, the
object and the hand start dragged on the workspace), draws the hand's movement with
the mouse, and the server replays it through the body (kinesthetic replay); every
accepted demonstration is written at once into the lesson folder in the dataset
format of ``docs/dataset.md``. Learn runs the learners on the lesson, Test reproduces
a new context on the body and shows its H.264 video. ``docs/studio.md`` has the
endpoints, the caps and the safety rules.

Modules: :mod:`~gavagai.studio.lesson` (the lesson folder, one writer),
:mod:`~gavagai.studio.teach` (requests -> checked episodes, replays),
:mod:`~gavagai.studio.jobs` (Learn and Test in the background),
:mod:`~gavagai.studio.app` (the routes).
"""

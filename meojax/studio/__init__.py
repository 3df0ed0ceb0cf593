"""`meojax studio`: the editing loop of the paper on one local web page. A 3D view of the motion, the
undo stack to view and compare, a chat box and a program editor, over one `Session`
(`server.Studio`); the page is `static/`, its API `docs/studio.md`."""

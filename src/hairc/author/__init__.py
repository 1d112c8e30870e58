"""The style author's loop around the text: watching a script, a 3D viewer in the browser, the
language server, diffs of grooms in IR terms and snapshot tests of a user's own styles."""

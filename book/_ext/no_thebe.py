"""Drop Thebe's scripts from every page: the book has no live-code button, and sphinx-thebe (which
Jupyter Book always loads) declares its constants twice, an error in every page's console."""


def _drop_thebe(app, pagename, templatename, context, doctree):
    def thebe(script) -> bool:
        name = str(getattr(script, "filename", None) or script)
        body = str(getattr(script, "attributes", {}).get("body", ""))
        return "thebe" in name or "THEBE_JS_URL" in body

    if "script_files" in context:
        context["script_files"] = [s for s in context["script_files"] if not thebe(s)]
    if "css_files" in context:
        context["css_files"] = [c for c in context["css_files"] if "thebe" not in str(getattr(c, "filename", c))]


def setup(app):
    app.connect("html-page-context", _drop_thebe, priority=900)
    return {"parallel_read_safe": True, "parallel_write_safe": True}

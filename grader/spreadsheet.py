"""Text cells that a spreadsheet shows as text, never runs as a formula.

A CSV cell that starts with ``=``, ``+``, ``-``, ``@``, a tab or a line break is taken as a
formula by Excel, LibreOffice and Google Sheets (CSV injection, OWASP). Student identities
come from file names the students chose, so every text cell we write gets a leading
apostrophe when it starts like that; spreadsheets then show the text as it is.

Examples
--------
>>> safe_cell("=HYPERLINK(\\"http://x\\")")
'\\'=HYPERLINK("http://x")'
>>> safe_cell("doejane_12345")
'doejane_12345'
"""

__all__ = ["safe_cell"]

FORMULA_START = ("=", "+", "-", "@", "\t", "\r", "\n", "\uff1d", "\uff0b", "\uff0d", "\uff20")
"""First characters that make a spreadsheet read a cell as a formula (ASCII and full-width)."""


def safe_cell(text):
    """Return ``text`` with a leading apostrophe when a spreadsheet would run it as a formula.

    Parameters
    ----------
    text : str

    Returns
    -------
    str
    """
    text = str(text)
    return "'" + text if text.startswith(FORMULA_START) else text

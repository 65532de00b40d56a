"""Reports a clinic files: one session, or a patient's course of sessions, as a printable HTML page and a PDF.

content   ReportContent: what a report says (the patient, the plan, the figures, the charts, who signed it), built
          once from the store and the session logs, then rendered by
html      a printable HTML page (Jinja2, autoescaped; the charts inline as PNG)
pdf       a PDF (ReportLab's platypus), the same content
"""

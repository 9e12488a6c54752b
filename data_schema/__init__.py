"""Schemas of every file that crosses a stage boundary.

Pydantic models (exported as JSON Schema files beside this module by
``python -m data_schema``) and pandera table schemas.  A stage can be run
alone on files made by hand as long as they validate here.
"""

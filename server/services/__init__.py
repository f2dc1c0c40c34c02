"""The server's queries and commands over the tables, each taking an explicit session (routes call these)."""

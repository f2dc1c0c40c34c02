"""The dashboard's static files (HTML, CSS, JS; no build step), shipped as a package so that the wheel installs them beside ``server``."""

"""The Viser operator view: the server and its lifecycle (view), the kitchen (scene), playback (replay), the panels."""

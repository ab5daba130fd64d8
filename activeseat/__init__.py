"""Command line and end-to-end pipeline of the activeseat workbench."""

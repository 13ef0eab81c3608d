"""The replay page: recorded trials played side by side, one viser scene per page."""

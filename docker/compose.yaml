# docker compose -f docker/compose.yaml up   (from the repository root; untested here: no Docker engine)
# The data folder (store, strain maps, token secret) lives in the named volume cuffguard-data.
# Set CUFFGUARD_ADMIN_PASSWORD (e.g. in a .env file beside this one), or read the one-time password that the
# first start writes (the first login replaces it):
#   docker compose -f docker/compose.yaml exec cuffguard cat /data/initial-admin-password
services:
  cuffguard:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    ports:
      - "127.0.0.1:8000:8000"   # the 3D view is served through it (viser listens on the container's loopback)
    environment:
      CUFFGUARD_ADMIN_PASSWORD: ${CUFFGUARD_ADMIN_PASSWORD:-}
    volumes:
      - cuffguard-data:/data
    restart: unless-stopped
volumes:
  cuffguard-data:

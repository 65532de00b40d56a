# cuffguard's session server in a container: `cuffguard serve` on 0.0.0.0:8000 with the data folder (the
# SQLite store, strain-map files, the token secret) in the volume /data. Not built in CI: no Docker engine
# runs on the development machines.
# Build from the repository root:  docker build -f docker/Dockerfile -t cuffguard .
# Run:  docker run -p 8000:8000 -v cuffguard-data:/data -e CUFFGUARD_ADMIN_PASSWORD=... cuffguard
#       (without CUFFGUARD_ADMIN_PASSWORD the first start writes a one-time password to /data/initial-admin-password:
#        docker exec ... cat /data/initial-admin-password; the first login replaces it)
FROM python:3.11-slim
WORKDIR /opt/cuffguard
COPY pyproject.toml README.md ./
COPY controller controller
COPY app app
COPY profiles profiles
COPY web web
RUN pip install --no-cache-dir . && useradd --system --home-dir /data cuffguard \
    && mkdir -p -m 0700 /data && chown cuffguard /data
ENV CUFFGUARD_PROFILES=/opt/cuffguard/profiles \
    CUFFGUARD_WEB=/opt/cuffguard/web \
    CUFFGUARD_HOST=0.0.0.0 \
    CUFFGUARD_PORT=8000 \
    CUFFGUARD_DATA=/data
USER cuffguard
VOLUME ["/data"]
EXPOSE 8000
# (the 3D view, viser, listens on 127.0.0.1 only and is served through port 8000, logged in)
CMD ["cuffguard", "serve"]

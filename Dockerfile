# Mirrors .ci/run's packages: g++ (in rust:1-bookworm) and nasm at build time (faster openh264), eSpeak NG at run time.
# (ffmpeg and chromium are only for the tests, so they are not in the image.)
# Build stage: the release binary.
FROM rust:1-bookworm AS build
RUN apt-get update -qq && apt-get install -y -qq --no-install-recommends nasm && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY . .
RUN cargo build --release --bin facegreet

# Run stage: slim Debian, non-root, data on a volume.
FROM debian:bookworm-slim
RUN apt-get update -qq && apt-get install -y -qq --no-install-recommends libespeak-ng1 \
    && rm -rf /var/lib/apt/lists/* && useradd --create-home --uid 10001 facegreet \
    && mkdir -p /data && chown facegreet /data
COPY --from=build /src/target/release/facegreet /usr/local/bin/facegreet
COPY --from=build /src/assets /usr/local/share/facegreet/assets
ENV FACEGREET_ASSETS=/usr/local/share/facegreet/assets
# Service renders run on the blocking pool's threads; any short-lived thread would get its own
# glibc malloc arena that keeps what it freed. Two arenas cap that (see BENCHMARKS.md, the site).
ENV MALLOC_ARENA_MAX=2
USER facegreet
VOLUME /data
EXPOSE 8080
HEALTHCHECK --interval=30s --timeout=5s --start-period=20s CMD ["facegreet", "health", "--url", "http://127.0.0.1:8080/healthz"]
ENTRYPOINT ["facegreet"]
CMD ["serve", "--addr", "0.0.0.0:8080", "--data-dir", "/data"]

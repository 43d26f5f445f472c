# bearing-cm with PostgreSQL. From the repository root:
#   docker compose -f docker/compose.yaml up --build
services:
  db:
    image: postgres:16
    environment:
      POSTGRES_USER: bcm
      POSTGRES_PASSWORD: bcm
      POSTGRES_DB: bcm
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U bcm -d bcm"]
      interval: 5s
      timeout: 5s
      retries: 10

  api:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    environment:
      BCM_DATABASE_URL: postgresql+psycopg://bcm:bcm@db:5432/bcm
    ports:
      - "8000:8000"
    volumes:
      - signals:/app/data
    depends_on:
      db:
        condition: service_healthy
    restart: unless-stopped

volumes:
  pgdata:
  signals:

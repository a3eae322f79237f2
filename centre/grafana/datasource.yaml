# Grafana provisioning: the centre's PostgreSQL as a data source
# (docs/centre.md, Grafana). Copy to /etc/grafana/provisioning/datasources/
# and give Grafana's server the environment variable SMAMID_GRAFANA_PASSWORD
# (the password of a read-only role, below). Grafana before 10.x names the
# type "postgres".
#
#   sudo -u postgres psql smamid -c "CREATE ROLE grafana LOGIN PASSWORD '...';
#     GRANT SELECT ON ALL TABLES IN SCHEMA public TO grafana"
apiVersion: 1
datasources:
  - name: smamid
    uid: smamid-centre
    type: grafana-postgresql-datasource
    access: proxy
    url: localhost:5432
    user: grafana
    jsonData:
      database: smamid
      sslmode: disable
      postgresVersion: 1500
      timescaledb: false
    secureJsonData:
      password: $SMAMID_GRAFANA_PASSWORD
    editable: false

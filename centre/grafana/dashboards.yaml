# Grafana provisioning: the smamid dashboards from the folder the package
# installs them in (docs/centre.md, Grafana). Copy to
# /etc/grafana/provisioning/dashboards/.
apiVersion: 1
providers:
  - name: smamid
    folder: smamid
    type: file
    disableDeletion: true
    allowUiUpdates: false
    options:
      path: /usr/share/smamid/grafana

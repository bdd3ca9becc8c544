apiVersion: v1
kind: Service
metadata:
  name: kcurve
spec:
  type: ClusterIP
  ports:
    - name: http
      port: 80
      targetPort: http

# independent flutter reference with scipy (same equations, written from system.md)
import numpy as np
from scipy.optimize import brentq
a=-0.569;b=0.075;ls=0.26;ra=0.033;rho=1.225;mw=0.851;Ia=2.431e-3;Cla=6.573;Cma=0
def A(U,ka):
    M=np.array([[mw,mw*ra],[mw*ra,Ia]]); Cme=(0.5+a)*Cla+2*Cma
    ql=rho*U**2*b*ls*Cla; qm=rho*U**2*b**2*ls*Cme
    K=np.array([[50, ql],[0,ka-qm]]); C=np.array([[14+ql/U, ql*(0.5-a)*b/U],[-qm/U, 0.042-qm*(0.5-a)*b/U]])
    return np.block([[np.zeros((2,2)),np.eye(2)],[-np.linalg.solve(M,K),-np.linalg.solve(M,C)]])
for ka in (0.3,0.77):
    g=lambda U: np.linalg.eigvals(A(U,ka)).real.max()
    U=brentq(g,10,20,xtol=1e-12); ev=np.linalg.eigvals(A(U,ka)); i=np.argmax(ev.real)
    print(ka, repr(U), repr(abs(ev[i].imag)/2/np.pi))
